"""`slimloc serve` for real: the API process with its embedded workers, killed (SIGKILL, the
whole process group) while jobs are running and queued, then started again: every job
finishes, none is left running."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from sqlalchemy import select

import tests.workers.handlers  # noqa: F401
from app import jobs
from app.config import Settings
from app.db import get_engine, migrate, session_factory
from app.models import Job
from tests.backends import FAST, REPO_ROOT, settings_env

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
