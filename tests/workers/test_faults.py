"""The job row and the queue reconcile on their own through real faults.

- the broker down (and restarted without persistence) while jobs are submitted: the workers'
  recovery loop re-sends the queued rows whose message was lost (they stayed queued for good);
- the database down: a running job rides out an outage shorter than the stale window (one
  failed heartbeat used to kill it), every job finishes after a longer one, and the broker's
  retry budget outlasts 100 s (it was 5 retries, 30 s);
- the storage read-only at publish, or full: the job fails with ``storage: read-only file
  system`` / ``storage: no space left on device`` (it stayed running, was retried and ended
  ``worker_lost``, the cause only in a log).

``SLIMLOC_TEST_DB_OUTAGE_S`` sets the long outage (default 6 s with the fast timings; 100 with
``STALE_AFTER_S`` left at its default is the issue's case, recorded in docs/benchmarks.md).
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from dramatiq.common import compute_backoff
from sqlalchemy import select
from sqlalchemy.engine import make_url

import tests.workers.handlers  # noqa: F401 -- registers the test.* kinds in this process
from app import jobs
from app.config import Settings
from app.db import get_engine, migrate, session_factory
from app.models import Job
from tests.backends import FAST, REPO_ROOT, settings_env
from tests.faults import PrivateRedis, TcpProxy, mount_namespace_command
from workers.queue import (
    RETRY_MAX_BACKOFF_MS,
    RETRY_MIN_BACKOFF_MS,
    retries_for_window,
    shortest_retry_delays_ms,
)

LONG_OUTAGE_S = float(os.environ.get("SLIMLOC_TEST_DB_OUTAGE_S", "6"))


def _create(settings: Settings, specs: list[tuple[str, dict]]) -> list[str]:
    with session_factory(get_engine(settings.database_url))() as session:
        ids = [
            jobs.create_job(session=session, kind=kind, params=params, settings=settings).id
            for kind, params in specs
        ]
        session.commit()
    return ids


def _rows(url: str, ids: list[str]) -> list[Job]:
    with session_factory(get_engine(url))() as session:
        rows = session.scalars(select(Job).where(Job.id.in_(ids))).all()
    return sorted(rows, key=lambda row: ids.index(row.id))


def _wait_finished(url: str, ids: list[str], timeout: float, logs: Callable[[], str]) -> list[Job]:
    deadline = time.monotonic() + timeout
    while True:
        rows = _rows(url, ids)
        if all(row.finished for row in rows):
            return rows
        if time.monotonic() > deadline:
            states = [(row.status, row.stage, row.attempts) for row in rows]
            raise AssertionError(f"not finished after {timeout} s: {states}\n{logs()}")
        time.sleep(0.2)


class Worker:
    """One `slimloc worker --processes 1` subprocess with its own log."""

    def __init__(self, settings: Settings, log: Path) -> None:
        self.log = log
        self.process = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "worker", "--processes", "1"],
            cwd=REPO_ROOT,
            env=settings_env(settings),
            stdout=open(log, "wb"),  # noqa: SIM115 -- owned by the child
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )

    def logs(self) -> str:
        return self.log.read_text(errors="replace")[-4000:]

    def stop(self) -> None:
        if self.process.poll() is None:
            os.killpg(self.process.pid, 15)
            try:
                self.process.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, 9)
                self.process.wait(5)


# ------------------------------------------------------------------------------ retry budget


def test_shortest_retry_delays_match_dramatiq_backoff() -> None:
    """The lower bounds the budget rests on, checked against dramatiq's own compute_backoff."""
    rng_state = random.getstate()
    try:
        random.seed(1234)
        bounds = shortest_retry_delays_ms(12)
        for attempt, bound in enumerate(bounds):
            drawn = [
                compute_backoff(
                    attempt, factor=RETRY_MIN_BACKOFF_MS, max_backoff=RETRY_MAX_BACKOFF_MS
                )[1]
                for _ in range(3000)
            ]
            assert min(drawn) >= bound, (attempt, min(drawn), bound)
            assert min(drawn) <= bound * 1.05 + 1, (attempt, min(drawn), bound)  # tight
    finally:
        random.setstate(rng_state)


def test_retry_budget_outlasts_a_100_second_database_outage(
    redis_namespace: str, tmp_path: Path
) -> None:
    """The run_job actor's retries (the message of a job whose row is unreachable) wait at
    least 100 s in all before dramatiq dead-letters the message (it used to be 30 s)."""
    from app.queue import redis_broker
    from workers.queue import declare_actor

    settings = Settings(
        data_dir=tmp_path, queue_url="redis://127.0.0.1:6379/0", queue_namespace=redis_namespace
    )
    actor = declare_actor(redis_broker(settings), settings)
    assert actor.options["min_backoff"] == RETRY_MIN_BACKOFF_MS
    assert actor.options["max_backoff"] == RETRY_MAX_BACKOFF_MS
    assert sum(shortest_retry_delays_ms(actor.options["max_retries"])) >= 100_000
    assert retries_for_window(100) <= actor.options["max_retries"]


# ------------------------------------------------------------------------------ database down


@pytest.fixture
def proxied(postgres_url: str, redis_namespace: str, tmp_path: Path) -> Iterator[tuple]:
    """(settings of the worker, through the proxy; direct url for the test; the proxy)."""
    url = make_url(postgres_url)
    proxy = TcpProxy(url.host or "127.0.0.1", url.port or 5432).up()
    proxied_url = url.set(port=proxy.port).render_as_string(hide_password=False)
    settings = Settings(
        data_dir=tmp_path,
        database_url=proxied_url,
        queue_url="redis://127.0.0.1:6379/0",
        queue_namespace=redis_namespace,
        workers=1,
        **{**FAST, "recovery_interval_s": 1.0},
    )
    migrate(postgres_url)
    try:
        yield settings, postgres_url, proxy
    finally:
        proxy.down()
        get_engine(proxied_url).dispose()


@pytest.mark.redis
@pytest.mark.postgres
@pytest.mark.slow
def test_running_job_rides_out_a_database_outage_shorter_than_the_stale_window(
    proxied: tuple, tmp_path: Path
) -> None:
    settings, direct_url, proxy = proxied
    marker = tmp_path / "started"
    [job_id] = _create(settings, [("test.sleep", {"seconds": 5, "marker": str(marker)})])
    worker = Worker(settings, tmp_path / "worker.log")
    try:
        deadline = time.monotonic() + 60
        while not (marker.exists() and marker.read_text()):
            assert time.monotonic() < deadline, worker.logs()
            time.sleep(0.05)
        pid = int(marker.read_text())
        proxy.down()
        time.sleep(0.5 * settings.stale_after_s)
        proxy.up()
        [row] = _wait_finished(direct_url, [job_id], 60, worker.logs)
    finally:
        worker.stop()
    assert (row.status, row.attempts) == ("succeeded", 1), (row.error, worker.logs())
    assert row.result["pid"] == pid  # the same job process computed on: nothing was redone
    assert "heartbeat failed" in worker.logs()


@pytest.mark.redis
@pytest.mark.postgres
@pytest.mark.slow
def test_every_job_finishes_after_a_database_outage_longer_than_the_stale_window(
    proxied: tuple, tmp_path: Path
) -> None:
    """The running job is given up after the stale window and requeued once the database is
    back; the messages consumed during the outage are retried until it is back."""
    settings, direct_url, proxy = proxied
    marker = tmp_path / "started"
    ids = _create(
        settings,
        [("test.sleep", {"seconds": 3, "marker": str(marker)})]
        + [("test.sleep", {"seconds": 0.2})] * 3,
    )
    worker = Worker(settings, tmp_path / "worker.log")
    try:
        deadline = time.monotonic() + 60
        while not marker.exists():
            assert time.monotonic() < deadline, worker.logs()
            time.sleep(0.05)
        proxy.down()
        time.sleep(max(LONG_OUTAGE_S, 2 * settings.stale_after_s))
        proxy.up()
        rows = _wait_finished(direct_url, ids, 120 + LONG_OUTAGE_S, worker.logs)
    finally:
        worker.stop()
    assert [row.status for row in rows] == ["succeeded"] * 4, worker.logs()
    assert "Retries exceeded" not in worker.logs()


# ------------------------------------------------------------------------------ broker down


@pytest.mark.postgres
@pytest.mark.slow
def test_jobs_submitted_while_the_broker_is_down_run_once_it_is_back(
    postgres_url: str, tmp_path: Path
) -> None:
    """Redis down at submission (the enqueue fails after the row committed) and restarted
    without persistence (the messages already in it are gone): every job still runs."""
    if not PrivateRedis.available():
        pytest.skip("redis-server is not installed")
    redis = PrivateRedis(tmp_path / "redis").start()
    settings = Settings(
        data_dir=tmp_path,
        database_url=postgres_url,
        queue_url=redis.url,
        workers=1,
        **{**FAST, "recovery_interval_s": 1.0, "enqueue_grace_s": 1.0},
    )
    migrate(postgres_url)
    worker = Worker(settings, tmp_path / "worker.log")
    try:
        [first] = _wait_finished(
            postgres_url, _create(settings, [("test.sleep", {"seconds": 0.1})]), 60, worker.logs
        )
        assert first.status == "succeeded"
        redis.stop()
        lost_at_submit = _create(settings, [("test.sleep", {"seconds": 0.1})] * 2)
        redis.start()
        # Sent, then wiped by a restart without persistence before a worker took them.
        worker.stop()
        lost_in_restart = _create(settings, [("test.sleep", {"seconds": 0.1})] * 2)
        redis.stop()
        redis.start()
        worker = Worker(settings, tmp_path / "worker-2.log")
        rows = _wait_finished(postgres_url, lost_at_submit + lost_in_restart, 60, worker.logs)
    finally:
        worker.stop()
        redis.stop()
    assert [row.status for row in rows] == ["succeeded"] * 4, worker.logs()


# ------------------------------------------------------------------------------ storage


PUBLISH = {"database": "faults", "kind": "points", "method": "greedy", "params": {}}

_WORKER_IN_NAMESPACE = """
import subprocess, sys
from app.config import get_settings
from workers.tasks import execute_job

settings = get_settings()
subprocess.run(["mount", "-t", "tmpfs", "-o", "size=" + sys.argv[2], "tmpfs",
                str(settings.artifacts_dir)], check=True)
print("status:", execute_job(sys.argv[1], settings=settings))
"""


def _run_in_mount_namespace(settings: Settings, job_id: str, tmpfs_size: str) -> str:
    prefix = mount_namespace_command()
    if prefix is None:
        pytest.skip("no private mount namespace here (unshare -m / -rm not permitted)")
    settings.artifacts_dir.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(
        [*prefix, sys.executable, "-c", _WORKER_IN_NAMESPACE, job_id, tmpfs_size],
        cwd=REPO_ROOT,
        env=settings_env(settings),
        capture_output=True,
        text=True,
        timeout=120,
    )
    return done.stdout + done.stderr


@pytest.mark.parametrize("database_url", ["sqlite"], indirect=True)
def test_read_only_storage_at_publish_is_the_jobs_recorded_error(
    settings: Settings, tmp_path: Path
) -> None:
    params = {**PUBLISH, "remount_read_only": True}
    [job_id] = _create(settings, [("test.publish", params)])
    output = _run_in_mount_namespace(settings, job_id, "4m")
    [row] = _rows(settings.database_url, [job_id])
    assert row.status == "failed", output
    assert row.error == {"code": "storage_error", "message": "storage: read-only file system"}
    assert "status: failed" in output


@pytest.mark.parametrize("database_url", ["sqlite"], indirect=True)
def test_full_storage_is_the_jobs_recorded_error(settings: Settings, tmp_path: Path) -> None:
    params = {**PUBLISH, "files": 100, "payload": "x" * 1000}  # 100 MB in a 256 KB tmpfs
    [job_id] = _create(settings, [("test.publish", params)])
    output = _run_in_mount_namespace(settings, job_id, "256k")
    [row] = _rows(settings.database_url, [job_id])
    assert row.status == "failed", output
    assert row.error == {"code": "storage_error", "message": "storage: no space left on device"}
