"""`slimloc serve` for real: the API process with its embedded workers, killed (SIGKILL, the
whole process group) while jobs are running and queued, then started again: every job
finishes, none is left running. And `slimloc serve` and `slimloc worker` stopped by SIGTERM or
SIGINT to their process group, even while they start: exit 0, one line, no trace."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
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

pytestmark = pytest.mark.slow


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _serve(settings: Settings, port: int, log: Path) -> subprocess.Popen:
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers", "2"],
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


def test_serve_killed_with_jobs_queued_finishes_them_after_restart(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "data", **FAST)
    migrate(settings.database_url)
    make_session = session_factory(get_engine(settings.database_url))
    with make_session() as session:
        ids = [
            jobs.create_job(
                session=session, kind="test.sleep", params={"seconds": 1.0}, settings=settings
            ).id
            for _ in range(4)
        ]
        session.commit()
    port = _free_port()
    log = tmp_path / "serve.log"
    server = _serve(settings, port, log)
    try:
        deadline = time.monotonic() + 60
        while True:
            with make_session() as session:
                statuses = session.scalars(select(Job.status).where(Job.id.in_(ids))).all()
            if "running" in statuses:
                break
            assert time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
    finally:
        os.killpg(server.pid, signal.SIGKILL)
        server.wait(10)
    with make_session() as session:
        statuses = session.scalars(select(Job.status).where(Job.id.in_(ids))).all()
    assert "queued" in statuses and "running" in statuses

    server = _serve(settings, port, log)
    try:
        deadline = time.monotonic() + 90
        while True:
            with make_session() as session:
                rows = session.scalars(select(Job).where(Job.id.in_(ids))).all()
            if all(row.finished for row in rows):
                break
            assert time.monotonic() < deadline, [(r.status, r.stage) for r in rows]
            time.sleep(0.2)
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(30)
    assert [row.status for row in rows] == ["succeeded"] * 4, log.read_text()
    # The jobs killed mid-run were redone: a second attempt, nothing left running.
    assert any(row.attempts == 2 for row in rows)


# ------------------------------------------------------------------------------ clean stops


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _wait_for_forkserver(process: subprocess.Popen, log: Path, timeout_s: float = 60) -> None:
    """Until the forkserver of ``process`` exists (it is importing the cores then)."""
    deadline = time.monotonic() + timeout_s
    while True:
        assert process.poll() is None, log.read_text()
        for child in _children(process.pid):
            try:
                if b"multiprocessing.forkserver" in Path(f"/proc/{child}/cmdline").read_bytes():
                    return
            except OSError:
                continue
        assert time.monotonic() < deadline, log.read_text()
        time.sleep(0.01)


@contextlib.contextmanager
def _slimloc(arguments: list[str], env: dict[str, str], log: Path) -> Iterator[subprocess.Popen]:
    """`slimloc ARGUMENTS` in a process group of its own, killed with it if still running."""
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", *arguments],
        cwd=REPO_ROOT,
        env=env,
        stdout=open(log, "ab"),  # noqa: SIM115 -- owned by the child
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        yield process
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(10)


def _assert_stopped_cleanly(process: subprocess.Popen, log: Path, sig: signal.Signals) -> None:
    code = process.wait(60)
    text = log.read_text(errors="replace")
    assert code == 0, text[-3000:]
    assert "Traceback" not in text, text[-3000:]
    assert "SIGTERM received" not in text, text[-3000:]  # glog's stack dump
    assert f"stopped ({sig.name})" in text, text[-3000:]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_serve_stopped_while_it_starts_exits_cleanly(tmp_path: Path, sig: signal.Signals) -> None:
    """Ctrl-C (SIGINT) or a service manager (SIGTERM) signals the whole process group, here
    while the forkserver imports the cores. It used to die half-way (SIGTERM; SIGINT: a
    KeyboardInterrupt trace), and the server's start-up failed with an EOFError trace."""
    settings = Settings(data_dir=tmp_path / "data", **FAST)
    log = tmp_path / "serve.log"
    env = {**settings_env(settings), "AUTH": "off", "LOG_FORMAT": "text"}
    arguments = ["serve", "--port", str(_free_port()), "--workers", "1"]
    with _slimloc(arguments, env, log) as process:
        _wait_for_forkserver(process, log)
        os.killpg(process.pid, sig)
        _assert_stopped_cleanly(process, log, sig)


@pytest.mark.redis
def test_worker_stopped_by_ctrl_c_exits_cleanly(tmp_path: Path, redis_namespace: str) -> None:
    """Ctrl-C in a terminal: SIGINT to the whole group, while the consumer's forkserver starts
    (the SIGTERM of `docker stop`, to the master alone: tests/workers/test_scale_out.py)."""
    settings = Settings(
        data_dir=tmp_path / "data",
        queue_url=REDIS_URL,
        queue_namespace=redis_namespace,
        workers=1,
        **FAST,
    )
    log = tmp_path / "worker.log"
    env = {**settings_env(settings), "LOG_FORMAT": "text"}
    with _slimloc(["worker", "--processes", "1"], env, log) as process:
        deadline = time.monotonic() + 60
        # The consumer's forkserver starts at its boot: signal while it imports the cores.
        while not any(_children(child) for child in _children(process.pid)):
            assert process.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.01)
        os.killpg(process.pid, signal.SIGINT)
        _assert_stopped_cleanly(process, log, signal.SIGINT)
