"""The worker's healthcheck (``python -m workers.health``, docker/compose.yaml) checks the consumer
processes of a real ``slimloc worker``: healthy while they consume, unhealthy when one is frozen
(SIGSTOP: alive to the kernel and to Redis, consuming nothing), when none runs, and after the
master stops."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from app.config import Settings
from app.db import migrate
from tests.backends import FAST, REDIS_URL, REPO_ROOT, settings_env

pytestmark = [pytest.mark.redis, pytest.mark.postgres, pytest.mark.slow]

MAX_AGE_S = 3.0


@pytest.fixture
def health_env(postgres_url: str, redis_namespace: str, tmp_path: Path) -> dict[str, str]:
    settings = Settings(
        data_dir=tmp_path / "data",
        database_url=postgres_url,
        queue_url=REDIS_URL,
        queue_namespace=redis_namespace,
        **FAST,
    )
    migrate(settings.database_url)
    (tmp_path / "tmp").mkdir()
    # Its own TMPDIR: the heartbeat folders of other workers on this machine are not seen.
    return {**settings_env(settings), "TMPDIR": str(tmp_path / "tmp")}


def _check(env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "workers.health", "--max-age", str(MAX_AGE_S)],
        cwd=REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=30,
    )


def _wait_for(env: dict[str, str], *, healthy: bool, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    while True:
        result = _check(env)
        if (result.returncode == 0) == healthy:
            return result.stdout + result.stderr
        if time.monotonic() > deadline:
            raise AssertionError(
                f"check still {'un' if healthy else ''}healthy after {timeout} s: "
                f"{result.stdout}{result.stderr}"
            )
        time.sleep(0.3)


@pytest.fixture
def worker(health_env: dict[str, str], tmp_path: Path) -> Iterator[subprocess.Popen]:
    with open(tmp_path / "worker.log", "wb") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "worker", "--processes", "2"],
            cwd=REPO_ROOT,
            env=health_env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    try:
        yield process
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(10)


def _beating_consumers(health_env: dict[str, str], master: int, timeout: float) -> list[int]:
    """The master's consumer pids, once each has beaten (after its start: imports, warm-up)."""
    folder = Path(health_env["TMPDIR"]) / "slimloc-worker-health" / str(master)
    deadline = time.monotonic() + timeout
    while True:
        pids = [int(pid) for pid in (folder / "pool").read_text().split()]
        if all((folder / str(pid)).exists() for pid in pids):
            return pids
        assert time.monotonic() < deadline, f"consumers {pids} did not beat in {timeout} s"
        time.sleep(0.3)


def test_no_worker_is_unhealthy(health_env: dict[str, str]) -> None:
    result = _check(health_env)
    assert result.returncode == 1
    assert "no running `slimloc worker`" in result.stderr


def test_check_follows_the_consumer_processes(
    health_env: dict[str, str], worker: subprocess.Popen
) -> None:
    _wait_for(health_env, healthy=True, timeout=60)
    pids = _beating_consumers(health_env, worker.pid, timeout=180)
    assert len(pids) == 2

    # Frozen: its process exists and its Redis connection is open, but it consumes nothing.
    os.kill(pids[0], signal.SIGSTOP)
    try:
        message = _wait_for(health_env, healthy=False, timeout=MAX_AGE_S + 10)
        assert f"worker process {pids[0]} (master {worker.pid})" in message
    finally:
        os.kill(pids[0], signal.SIGCONT)
    _wait_for(health_env, healthy=True, timeout=10)

    # Stopped: the master removes its folder; no worker is left to vouch for.
    os.killpg(worker.pid, signal.SIGTERM)
    worker.wait(30)
    message = _wait_for(health_env, healthy=False, timeout=5)
    assert "no running `slimloc worker`" in message
