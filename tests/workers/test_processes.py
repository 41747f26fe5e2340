"""No process outlives its owner; a crashed worker process is replaced, its siblings untouched.

Real processes throughout: the embedded pool of this process, `slimloc serve` and
`slimloc worker` subprocesses, each in its own session so that its whole tree (forkserver,
worker processes, job processes) shares one process group, which is what "no orphan" is
checked on. A dead process is one that is gone or a zombie (a reparented child nobody reaped).
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import pytest

import tests.workers.handlers  # noqa: F401 -- registers the test.* kinds in this process
from app import jobs
from app.config import Settings
from app.db import get_engine, migrate, session_factory
from app.models import Job
from tests.backends import FAST, REDIS_URL, REPO_ROOT, settings_env
from workers.queue import start_embedded_workers

ORPHAN_DEADLINE_S = 2.0


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as handle:
            state = handle.read().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


def _group(pgid: int) -> set[int]:
    """Live processes of process group ``pgid``."""
    found = set()
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError):
            continue
        if int(fields[2]) == pgid and fields[0] not in ("Z", "X"):
            found.add(int(entry))
    return found


def _describe(pids: set[int]) -> dict[int, str]:
    described = {}
    for pid in sorted(pids):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as handle:
                described[pid] = handle.read().replace(b"\0", b" ").decode(errors="replace")[:200]
        except OSError:
            described[pid] = "?"
    return described


def _within(seconds: float, condition: Callable[[], bool]) -> float | None:
    """Seconds until ``condition()`` held, or None if it did not within ``seconds``."""
    started = time.monotonic()
    while time.monotonic() - started < seconds:
        if condition():
            return time.monotonic() - started
        time.sleep(0.02)
    return time.monotonic() - started if condition() else None


def _wait_for(path: Path, timeout: float = 60.0, log: Callable[[], str] = lambda: "") -> int:
    deadline = time.monotonic() + timeout
    while not (path.exists() and path.read_text()):
        assert time.monotonic() < deadline, f"{path} never appeared\n{log()}"
        time.sleep(0.05)
    return int(path.read_text())


def _row(settings: Settings, job_id: str) -> Job:
    with session_factory(get_engine(settings.database_url))() as session:
        row = session.get(Job, job_id)
        assert row is not None
        return row


def _wait_status(settings: Settings, job_id: str, timeout: float, log: Callable[[], str]) -> Job:
    deadline = time.monotonic() + timeout
    while True:
        row = _row(settings, job_id)
        if row.finished:
            return row
        assert time.monotonic() < deadline, f"{(row.status, row.stage)}\n{log()}"
        time.sleep(0.1)


def _create(settings: Settings, kind: str, params: dict) -> str:
    with session_factory(get_engine(settings.database_url))() as session:
        job = jobs.create_job(session=session, kind=kind, params=params, settings=settings)
        session.commit()
        return job.id


def _kill_group(pgid: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(pgid, signal.SIGKILL)


# ------------------------------------------------------------------------------ embedded


def test_job_process_dies_with_its_sigkilled_worker_and_its_staging_is_removed(
    settings: Settings, tmp_path: Path
) -> None:
    """The job process is forked by its worker: it inherited both ends of its "alive" pipe
    and computed on beside the rerun. Now it dies within 2 s, and the dead worker's staging
    folder goes with its job's recovery."""
    marker = tmp_path / "job-pid"
    job_id = _create(settings, "test.stubborn", {"seconds": 60, "marker": str(marker)})
    pool = start_embedded_workers(settings, processes=1)
    try:
        child = _wait_for(marker)
        [worker_pid] = pool.pids
        staging = settings.artifacts_dir / ".staging"
        owned = [p for p in staging.iterdir() if p.name.startswith(f"{worker_pid}@")]
        assert len(owned) == 1, list(staging.iterdir())
        marker.unlink()
        os.kill(worker_pid, signal.SIGKILL)
        assert _within(ORPHAN_DEADLINE_S, lambda: not _alive(child)) is not None
        # The pool replaces the worker and requeues the job at once; the new run starts.
        assert _wait_for(marker) != child
        assert not owned[0].exists()
        row = _row(settings, job_id)
        assert (row.status, row.attempts) == ("running", 2)
    finally:
        pool.stop()


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _serve(settings: Settings, port: int, log: Path, workers: int = 1) -> subprocess.Popen:
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers", str(workers)],
        cwd=REPO_ROOT,
        env=settings_env(settings),
        stdout=open(log, "ab"),  # noqa: SIM115 -- owned by the child
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60
    while True:
        assert process.poll() is None, log.read_text()
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                return process
        except httpx.HTTPError:
            pass
        assert time.monotonic() < deadline, log.read_text()
        time.sleep(0.2)


@pytest.mark.slow
def test_sigkilled_server_leaves_no_process_and_its_restart_runs_the_job(tmp_path: Path) -> None:
    """SIGKILL of the `slimloc serve` pid alone: its forkserver, worker and job processes are
    gone within 2 s (they used to run on under PID 1 and claim jobs beside the next server's
    workers); the job, handed back, is finished by the restarted server."""
    settings = Settings(data_dir=tmp_path / "data", **FAST)
    migrate(settings.database_url)
    marker = tmp_path / "job-pid"
    job_id = _create(settings, "test.sleep", {"seconds": 30, "marker": str(marker)})
    log = tmp_path / "serve.log"
    port = _free_port()
    server = _serve(settings, port, log)
    try:
        child = _wait_for(marker, log=log.read_text)
        assert len(_group(server.pid)) >= 4  # server, forkserver, worker, job
        os.kill(server.pid, signal.SIGKILL)
        server.wait(5)
        left = _within(ORPHAN_DEADLINE_S, lambda: not _group(server.pid))
        assert left is not None, (_describe(_group(server.pid)), log.read_text())
        assert not _alive(child)
    finally:
        _kill_group(server.pid)
    row = _row(settings, job_id)
    assert (row.status, row.attempts) == ("queued", 0), (row.stage, log.read_text())
    with session_factory(get_engine(settings.database_url))() as session:
        session.get(Job, job_id).params = {"seconds": 0.2}  # type: ignore[union-attr]
        session.commit()
    server = _serve(settings, port, log)
    try:
        row = _wait_status(settings, job_id, 60, log.read_text)
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(30)
    assert (row.status, row.attempts) == ("succeeded", 1), log.read_text()
    assert _within(ORPHAN_DEADLINE_S, lambda: not _group(server.pid)) is not None


# ------------------------------------------------------------------------------ scale-out


@pytest.fixture
def scale_settings(postgres_url: str, redis_namespace: str, tmp_path: Path) -> Settings:
    result = Settings(
        data_dir=tmp_path,
        database_url=postgres_url,
        queue_url=REDIS_URL,
        queue_namespace=redis_namespace,
        workers=1,
        **FAST,
    )
    migrate(result.database_url)
    return result


@pytest.fixture
def worker_master(scale_settings: Settings, tmp_path: Path) -> Iterator[Callable[[int], tuple]]:
    started: list[subprocess.Popen] = []

    def start(processes: int) -> tuple[subprocess.Popen, Path]:
        log = tmp_path / f"worker-{len(started)}.log"
        process = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "worker", "--processes", str(processes)],
            cwd=REPO_ROOT,
            env=settings_env(scale_settings),
            stdout=open(log, "wb"),  # noqa: SIM115 -- owned by the child
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        started.append(process)
        return process, log

    yield start
    for process in started:
        _kill_group(process.pid)
        process.wait(10)


def _consumers(master: subprocess.Popen) -> set[int]:
    """The master's direct children: its consumer processes."""
    children = set()
    for pid in _group(master.pid) - {master.pid}:
        with open(f"/proc/{pid}/stat") as handle:
            if int(handle.read().rsplit(")", 1)[1].split()[1]) == master.pid:
                children.add(pid)
    return children


@pytest.mark.redis
@pytest.mark.postgres
@pytest.mark.slow
def test_crashed_worker_process_is_replaced_its_sibling_keeps_running(
    scale_settings: Settings, worker_master, tmp_path: Path
) -> None:
    """`slimloc worker --processes 2`, the process running a job SIGKILLed: its job process
    dies within 2 s, the sibling keeps running (dramatiq's master used to stop it and exit),
    a replacement starts, and the job is redone."""
    master, log = worker_master(2)
    marker = tmp_path / "job-pid"
    job_id = _create(scale_settings, "test.stubborn", {"seconds": 60, "marker": str(marker)})
    child = _wait_for(marker, log=log.read_text)
    consumers = _consumers(master)
    assert len(consumers) == 2, log.read_text()
    worker_pid = int(_row(scale_settings, job_id).worker.rsplit(":", 1)[1])  # type: ignore[union-attr]
    assert worker_pid in consumers
    [sibling] = consumers - {worker_pid}
    marker.unlink()
    os.kill(worker_pid, signal.SIGKILL)
    assert _within(ORPHAN_DEADLINE_S, lambda: not _alive(child)) is not None
    rerun = _wait_for(marker, timeout=30, log=log.read_text)
    assert rerun != child
    assert master.poll() is None and _alive(sibling), log.read_text()
    now = _consumers(master)
    assert sibling in now and worker_pid not in now and len(now) == 2, log.read_text()
    assert _row(scale_settings, job_id).attempts == 2


@pytest.mark.redis
@pytest.mark.postgres
@pytest.mark.slow
def test_sigkilled_worker_master_leaves_no_process(
    scale_settings: Settings, worker_master, tmp_path: Path
) -> None:
    """SIGKILL of the `slimloc worker` master: its worker processes (and their forkservers and
    job processes) are gone within 2 s, instead of consuming jobs under PID 1; the running
    job is handed back to the queue."""
    master, log = worker_master(2)
    marker = tmp_path / "job-pid"
    job_id = _create(scale_settings, "test.sleep", {"seconds": 60, "marker": str(marker)})
    child = _wait_for(marker, log=log.read_text)
    os.kill(master.pid, signal.SIGKILL)
    master.wait(5)
    left = _within(ORPHAN_DEADLINE_S, lambda: not _group(master.pid))
    assert left is not None, (_describe(_group(master.pid)), log.read_text()[-3000:])
    assert not _alive(child)
    row = _row(scale_settings, job_id)
    assert (row.status, row.attempts) == ("queued", 0), (row.stage, log.read_text())
