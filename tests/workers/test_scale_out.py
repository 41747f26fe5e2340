"""Scale-out: the Redis on this machine, PostgreSQL, and two real `slimloc worker` processes.

Ten queued jobs all succeed; a worker SIGKILLed in the middle of a job has that job finished
by the other worker (dramatiq redelivers the unacknowledged message once the dead worker's
Redis heartbeat expires; recovery requeues it once its job heartbeat goes stale) and no job
ends running. The jobs of the first test are queued before any worker starts.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from sqlalchemy import select

import tests.workers.handlers  # noqa: F401
from app import jobs
from app.config import Settings
from app.db import get_engine, migrate, session_factory
from app.models import Job
from tests.backends import FAST, REDIS_URL, REPO_ROOT, settings_env

pytestmark = [pytest.mark.redis, pytest.mark.postgres, pytest.mark.slow]


@pytest.fixture
def scale_settings(
    postgres_url: str, redis_namespace: str, tmp_path: Path, request: pytest.FixtureRequest
) -> Settings:
    overrides = getattr(request, "param", {})
    result = Settings(
        data_dir=tmp_path,
        database_url=postgres_url,
        queue_url=REDIS_URL,
        queue_namespace=redis_namespace,
        workers=1,
        **{**FAST, **overrides},
    )
    migrate(result.database_url)
    return result


class Workers:
    """`slimloc worker` processes, each in its own process group (killed as a whole)."""

    def __init__(self, settings: Settings, log_dir: Path) -> None:
        self.env = settings_env(settings)
        self.log_dir = log_dir
        self.processes: list[subprocess.Popen] = []

    def start(self) -> subprocess.Popen:
        log = open(self.log_dir / f"worker-{len(self.processes)}.log", "wb")  # noqa: SIM115
        process = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "worker", "--processes", "1"],
            cwd=REPO_ROOT,
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.processes.append(process)
        return process

    def group_pids(self, process: subprocess.Popen) -> set[int]:
        """Pids in the process group of ``process`` (the dramatiq master and its workers)."""
        output = subprocess.run(
            ["ps", "-e", "-o", "pid=,pgid="], capture_output=True, text=True, check=True
        ).stdout
        return {
            int(pid)
            for pid, pgid in (line.split() for line in output.splitlines())
            if int(pgid) == process.pid
        }

    def kill(self, process: subprocess.Popen) -> None:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(10)

    def stop_all(self) -> None:
        for process in self.processes:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGTERM)
        for process in self.processes:
            try:
                process.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait(5)

    def logs(self) -> str:
        return "\n".join(
            f"--- {path.name}\n{path.read_text(errors='replace')[-3000:]}"
            for path in sorted(self.log_dir.glob("worker-*.log"))
        )


@pytest.fixture
def workers(scale_settings: Settings, tmp_path: Path) -> Iterator[Workers]:
    pool = Workers(scale_settings, tmp_path)
    try:
        yield pool
    finally:
        pool.stop_all()


def _enqueue(settings: Settings, specs: list[tuple[str, dict]]) -> list[str]:
    with session_factory(get_engine(settings.database_url))() as session:
        ids = [
            jobs.create_job(session=session, kind=kind, params=params, settings=settings).id
            for kind, params in specs
        ]
        session.commit()
    return ids


def _rows(settings: Settings, ids: list[str]) -> list[Job]:
    with session_factory(get_engine(settings.database_url))() as session:
        rows = session.scalars(select(Job).where(Job.id.in_(ids))).all()
    return sorted(rows, key=lambda row: ids.index(row.id))


def _wait_finished(
    settings: Settings, ids: list[str], workers: Workers, timeout: float
) -> list[Job]:
    deadline = time.monotonic() + timeout
    while True:
        rows = _rows(settings, ids)
        if all(row.finished for row in rows):
            return rows
        if time.monotonic() > deadline:
            states = [(row.status, row.stage, row.worker) for row in rows]
            raise AssertionError(f"not finished after {timeout} s: {states}\n{workers.logs()}")
        time.sleep(0.2)


def test_ten_queued_jobs_all_succeed_on_two_workers(
    scale_settings: Settings, workers: Workers
) -> None:
    """The jobs are queued while no worker runs (the queue outlives every process, the API
    included: nothing but Redis holds them) and all finish once two workers start."""
    ids = _enqueue(scale_settings, [("test.sleep", {"seconds": 0.8})] * 10)
    time.sleep(0.5)
    assert [row.status for row in _rows(scale_settings, ids)] == ["queued"] * 10
    workers.start()
    workers.start()
    rows = _wait_finished(scale_settings, ids, workers, timeout=90)
    assert [row.status for row in rows] == ["succeeded"] * 10, workers.logs()
    assert all(row.attempts == 1 for row in rows)
    # Both workers took part (each has one dramatiq process with one thread).
    assert len({row.worker for row in rows}) == 2, workers.logs()


# Each path alone brings the job back: dramatiq's redelivery of the unacknowledged message
# (stale-job recovery switched off), and recovery (the dead worker never looks dead to Redis).
@pytest.mark.parametrize(
    "scale_settings",
    [
        pytest.param({"recovery_interval_s": 3600.0}, id="redelivery"),
        pytest.param({"queue_heartbeat_timeout_s": 3600.0}, id="recovery"),
    ],
    indirect=True,
)
def test_sigkilled_worker_mid_job_its_job_succeeds_on_the_other(
    scale_settings: Settings, workers: Workers, tmp_path: Path
) -> None:
    first = workers.start()
    second = workers.start()
    marker = tmp_path / "started"
    [victim_job] = _enqueue(scale_settings, [("test.sleep", {"seconds": 4, "marker": str(marker)})])
    others = _enqueue(scale_settings, [("test.sleep", {"seconds": 0.3})] * 3)
    deadline = time.monotonic() + 60
    while not marker.exists():
        assert time.monotonic() < deadline, workers.logs()
        time.sleep(0.05)
    [row] = _rows(scale_settings, [victim_job])
    assert row.status == "running"
    dead_pid = int(row.worker.rsplit(":", 1)[1])
    victim = first if dead_pid in workers.group_pids(first) else second
    survivor = second if victim is first else first
    assert dead_pid in workers.group_pids(victim)
    workers.kill(victim)
    rows = _wait_finished(scale_settings, [victim_job, *others], workers, timeout=90)
    assert [r.status for r in rows] == ["succeeded"] * 4, workers.logs()
    redone = rows[0]
    assert redone.attempts == 2
    assert int(redone.worker.rsplit(":", 1)[1]) in workers.group_pids(survivor)
    with session_factory(get_engine(scale_settings.database_url))() as session:
        assert session.scalars(select(Job).where(Job.status == "running")).all() == []


def test_stopped_worker_hands_its_job_back(
    scale_settings: Settings, workers: Workers, tmp_path: Path
) -> None:
    """SIGTERM to `slimloc worker` (what `docker stop` sends): the running job is handed back
    to the queue, attempt not counted, and another worker finishes it."""
    first = workers.start()
    marker = tmp_path / "started"
    [job_id] = _enqueue(scale_settings, [("test.sleep", {"seconds": 30, "marker": str(marker)})])
    deadline = time.monotonic() + 60
    while not marker.exists():
        assert time.monotonic() < deadline, workers.logs()
        time.sleep(0.05)
    first.send_signal(signal.SIGTERM)
    first.wait(30)
    [row] = _rows(scale_settings, [job_id])
    assert (row.status, row.attempts, row.worker) == ("queued", 0, None), workers.logs()
    with session_factory(get_engine(scale_settings.database_url))() as session:
        job = session.get(Job, job_id)
        job.params = {"seconds": 0.2}  # the second run need not take 30 s
        session.commit()
    workers.start()
    [row] = _wait_finished(scale_settings, [job_id], workers, timeout=60)
    assert (row.status, row.attempts) == ("succeeded", 1), workers.logs()


def test_worker_serves_the_metrics_of_its_processes(
    scale_settings: Settings, tmp_path: Path
) -> None:
    """METRICS_PORT: a `slimloc worker` (on a machine of its own in a deployment) serves what
    its consumer processes counted, read from its multiprocess folder."""
    from prometheus_client.parser import text_string_to_metric_families

    from tests.faults import free_port

    port = free_port()
    pool = Workers(scale_settings.model_copy(update={"metrics_port": port}), tmp_path)
    try:
        pool.start()
        ids = _enqueue(scale_settings, [("test.sleep", {"seconds": 0.2})] * 3)
        rows = _wait_finished(scale_settings, ids, pool, timeout=90)
        assert [row.status for row in rows] == ["succeeded"] * 3, pool.logs()
        text = httpx.get(f"http://127.0.0.1:{port}/metrics", timeout=10).text
    finally:
        pool.stop_all()
    values = {
        (sample.name, tuple(sorted(sample.labels.items()))): sample.value
        for family in text_string_to_metric_families(text)
        for sample in family.samples
    }
    finished = ("slimloc_jobs_finished_total", (("kind", "test.sleep"), ("status", "succeeded")))
    duration = (
        "slimloc_job_duration_seconds_count",
        (("kind", "test.sleep"), ("status", "succeeded")),
    )
    assert values.get(finished) == 3, text
    assert values.get(duration) == 3, text
    assert "slimloc worker: stopped (SIGTERM)" in pool.logs()
