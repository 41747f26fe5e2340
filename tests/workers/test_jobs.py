"""The job lifecycle on SQLite and PostgreSQL: claim, progress, failure, crash, cancel,
recovery of dead workers, idempotent re-delivery, enqueue only after commit.

Jobs run through :func:`workers.tasks.execute_job` in this process, their bodies in real child
processes (kinds from tests/workers/handlers.py).
"""

from __future__ import annotations

import os
import threading
import time
from datetime import timedelta
from pathlib import Path

import pytest
from sqlalchemy import select

import tests.workers.handlers  # noqa: F401 -- registers the test.* job kinds here too
from app import jobs
from app.config import Settings
from app.models import Job, Version, utcnow
from app.store import ArtifactStore
from workers.tasks import execute_job


def _create(session_maker, settings: Settings, job_kind: str, **params) -> str:  # type: ignore[no-untyped-def]
    with session_maker() as session:
        job = jobs.create_job(session=session, kind=job_kind, params=params, settings=settings)
        session.commit()
        return job.id


def _job(session_maker, job_id: str) -> Job:  # type: ignore[no-untyped-def]
    with session_maker() as session:
        job = session.get(Job, job_id)
        assert job is not None
        return job


def _wait_for(predicate, timeout: float = 20.0, interval: float = 0.05):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"condition not met within {timeout} s")


def test_job_succeeds_with_progress_and_result(settings: Settings, session_maker) -> None:
    job_id = _create(session_maker, settings, "test.sleep", seconds=1.0)
    seen: list[tuple[str, float, str | None]] = []
    runner = threading.Thread(target=execute_job, args=(job_id,), kwargs={"settings": settings})
    runner.start()
    while runner.is_alive():
        job = _job(session_maker, job_id)
        seen.append((job.status, job.progress, job.stage))
        time.sleep(0.1)
    runner.join()
    job = _job(session_maker, job_id)
    assert job.status == "succeeded"
    assert job.progress == 1.0
    assert job.attempts == 1
    assert job.result is not None and job.result["slept"] == 1.0
    # The body ran in another process than this one (the supervisor).
    assert job.result["pid"] != os.getpid()
    assert job.worker == jobs.worker_identity()
    assert job.started_at is not None and job.finished_at is not None
    assert job.started_at <= job.finished_at
    running = [(p, s) for status, p, s in seen if status == "running"]
    assert any(0.0 < p < 1.0 and s and s.startswith("sleeping") for p, s in running), seen
    progress_values = [p for p, _ in running]
    assert progress_values == sorted(progress_values)


def test_input_error_fails_the_job_naming_the_field(settings: Settings, session_maker) -> None:
    job_id = _create(session_maker, settings, "test.invalid")
    assert execute_job(job_id, settings=settings) == "failed"
    job = _job(session_maker, job_id)
    assert job.status == "failed"
    assert job.error == {
        "code": "invalid_input",
        "message": "threshold must be positive",
        "field": "params.threshold",
    }


def test_input_error_naming_a_file_records_no_server_path(
    settings: Settings, session_maker
) -> None:
    """A core names the file it could not use in ``field`` (the CLI prints it); a job records
    its name only (a reduction of a dataset whose graph had no edges recorded the graph's full
    path under the artifacts folder)."""
    job_id = _create(session_maker, settings, "test.file_input")
    assert execute_job(job_id, settings=settings) == "failed"
    error = _job(session_maker, job_id).error
    assert error == {
        "code": "invalid_input",
        "message": "no edges: every similarity is zero",
        "field": "graph.npz",
    }


def test_unexpected_error_is_recorded_without_server_paths(
    settings: Settings, session_maker
) -> None:
    """Users read a job's error: it names the problem, never a server path or a traceback
    (those go to the log)."""
    job_id = _create(session_maker, settings, "test.broken")
    assert execute_job(job_id, settings=settings) == "failed"
    error = _job(session_maker, job_id).error
    assert error is not None and set(error) == {"code", "message"}
    assert error["code"] == "job_failed"
    assert "FileNotFoundError" in error["message"] and "graph.npz" in error["message"]
    assert "/" not in error["message"], error
    assert "handlers.py" not in error["message"]


def test_a_crash_fails_only_its_job(settings: Settings, session_maker) -> None:
    crash_id = _create(session_maker, settings, "test.crash")
    assert execute_job(crash_id, settings=settings) == "failed"
    job = _job(session_maker, crash_id)
    assert job.error is not None and job.error["code"] == "job_crashed"
    assert "signal 11" in job.error["message"]
    # The supervising process (this one) survived and runs the next job.
    next_id = _create(session_maker, settings, "test.sleep", seconds=0.1)
    assert execute_job(next_id, settings=settings) == "succeeded"


def test_unknown_kind_fails_with_a_clear_error(settings: Settings, session_maker) -> None:
    job_id = _create(session_maker, settings, "no-such-kind")
    assert execute_job(job_id, settings=settings) == "failed"
    error = _job(session_maker, job_id).error
    assert error is not None and error["code"] == "unknown_job_kind"
    assert "test.sleep" in error["message"]


def test_cancel_queued_job_is_immediate_and_never_runs(settings: Settings, session_maker) -> None:
    job_id = _create(session_maker, settings, "test.sleep", seconds=0.1)
    with session_maker() as session:
        job = jobs.request_cancel(session=session, job=session.get(Job, job_id))
        session.commit()
        assert job.status == "cancelled"
    assert execute_job(job_id, settings=settings) == "skipped"
    job = _job(session_maker, job_id)
    assert job.status == "cancelled" and job.attempts == 0 and job.started_at is None


@pytest.mark.parametrize("kind", ["test.sleep", "test.stubborn"])
def test_cancel_running_job_stops_it(
    settings: Settings, session_maker, tmp_path: Path, kind: str
) -> None:
    """A cooperative body stops at its next should_stop(); one that never polls is killed
    after cancel_grace_s."""
    marker = tmp_path / "started"
    job_id = _create(session_maker, settings, kind, seconds=60, marker=str(marker))
    outcome: list[str] = []
    runner = threading.Thread(target=lambda: outcome.append(execute_job(job_id, settings=settings)))
    runner.start()
    _wait_for(marker.exists)
    child_pid = int(marker.read_text())
    requested = time.monotonic()
    with session_maker() as session:
        job = jobs.request_cancel(session=session, job=session.get(Job, job_id))
        session.commit()
        assert job.status == "running" and job.cancel_requested
    runner.join(30)
    elapsed = time.monotonic() - requested
    assert outcome == ["cancelled"]
    job = _job(session_maker, job_id)
    assert job.status == "cancelled" and job.finished_at is not None
    bound = settings.heartbeat_interval_s + settings.cancel_grace_s + 3.0
    assert elapsed < bound
    with pytest.raises(ProcessLookupError):
        os.kill(child_pid, 0)


def _make_running(session_maker, job_id: str, *, attempts: int, age_s: float, cancel=False):  # type: ignore[no-untyped-def]
    """Put a job in the state a worker that died mid-job leaves it in."""
    with session_maker() as session:
        job = session.get(Job, job_id)
        job.status = "running"
        job.attempts = attempts
        job.worker = "deadhost:1"
        job.heartbeat_at = utcnow() - timedelta(seconds=age_s)
        job.started_at = job.heartbeat_at
        job.cancel_requested = cancel
        session.commit()


def test_recover_stale_jobs(settings: Settings, session_maker) -> None:
    stale_retry = _create(session_maker, settings, "test.sleep", seconds=0.1)
    stale_last = _create(session_maker, settings, "test.sleep", seconds=0.1)
    stale_cancel = _create(session_maker, settings, "test.sleep", seconds=0.1)
    fresh = _create(session_maker, settings, "test.sleep", seconds=0.1)
    old = settings.stale_after_s + 5
    _make_running(session_maker, stale_retry, attempts=1, age_s=old)
    _make_running(session_maker, stale_last, attempts=settings.max_attempts, age_s=old)
    _make_running(session_maker, stale_cancel, attempts=1, age_s=old, cancel=True)
    _make_running(session_maker, fresh, attempts=1, age_s=0)
    with session_maker() as session:
        assert jobs.recover_stale_jobs(session=session, settings=settings) == 3
    assert _job(session_maker, stale_retry).status == "queued"
    failed = _job(session_maker, stale_last)
    assert failed.status == "failed" and failed.error["code"] == "worker_lost"
    assert _job(session_maker, stale_cancel).status == "cancelled"
    assert _job(session_maker, fresh).status == "running"
    # The requeued job runs to completion as its second attempt.
    assert execute_job(stale_retry, settings=settings) == "succeeded"
    assert _job(session_maker, stale_retry).attempts == 2


def test_duplicate_message_for_a_live_holders_job_is_dropped(
    settings: Settings, session_maker
) -> None:
    """A duplicate message for a job a live worker runs (fresh heartbeat) does not run it
    again, nor wait for it."""
    job_id = _create(session_maker, settings, "test.sleep", seconds=0.1)
    _make_running(session_maker, job_id, attempts=1, age_s=0)
    started = time.monotonic()
    assert execute_job(job_id, settings=settings) == "skipped"
    assert time.monotonic() - started < settings.stale_after_s
    job = _job(session_maker, job_id)
    assert (job.status, job.attempts, job.worker) == ("running", 1, "deadhost:1")


def test_redelivered_message_waits_while_the_holder_finishes(
    settings: Settings, session_maker
) -> None:
    """The holder stopped heartbeating but was not dead after all: it finishes the job while
    the redelivered message waits, and the message does nothing."""
    job_id = _create(session_maker, settings, "test.sleep", seconds=0.1)
    _make_running(session_maker, job_id, attempts=1, age_s=settings.stale_after_s / 2)

    def holder_finishes() -> None:
        time.sleep(0.5)
        with session_maker() as session:
            assert jobs.finish_job(
                session=session,
                job_id=job_id,
                worker="deadhost:1",
                status="succeeded",
                result={"by": "holder"},
            )

    holder = threading.Thread(target=holder_finishes)
    holder.start()
    assert execute_job(job_id, settings=settings) == "skipped"
    holder.join()
    job = _job(session_maker, job_id)
    assert job.result == {"by": "holder"} and job.attempts == 1


def test_redelivered_message_takes_over_a_dead_workers_job(
    settings: Settings, session_maker
) -> None:
    job_id = _create(session_maker, settings, "test.sleep", seconds=0.1)
    # Its worker died a moment ago: the heartbeat goes stale while the message waits.
    _make_running(session_maker, job_id, attempts=1, age_s=settings.stale_after_s - 0.5)
    assert execute_job(job_id, settings=settings) == "succeeded"
    job = _job(session_maker, job_id)
    assert job.attempts == 2 and job.worker == jobs.worker_identity()
    # A message delivered again after success does nothing.
    finished_at = job.finished_at
    assert execute_job(job_id, settings=settings) == "skipped"
    assert _job(session_maker, job_id).finished_at == finished_at


def test_job_whose_version_exists_is_not_run_twice(settings: Settings, session_maker) -> None:
    params = {"database": "idem", "kind": "keyframes", "method": "greedy", "files": 2}
    job_id = _create(session_maker, settings, "test.publish", **params)
    assert execute_job(job_id, settings=settings) == "succeeded"
    # Simulate a worker that published, then died before recording the result.
    _make_running(session_maker, job_id, attempts=1, age_s=settings.stale_after_s + 1)
    assert execute_job(job_id, settings=settings) == "succeeded"
    with session_maker() as session:
        versions = session.scalars(select(Version).where(Version.name == "idem")).all()
        assert [v.version for v in versions] == [1]
        job = session.get(Job, job_id)
        assert job.result["version"] == 1 and job.status == "succeeded"
    store = ArtifactStore(settings.artifacts_dir)
    assert sorted(p.name for p in store.database_dir("idem").iterdir()) == ["1"]


def test_list_jobs_filters_and_paginates(settings: Settings, session_maker) -> None:
    ids = [_create(session_maker, settings, "test.sleep", seconds=0.01) for _ in range(5)]
    with session_maker() as session:
        jobs.request_cancel(session=session, job=session.get(Job, ids[0]))
        session.commit()
        page, total = jobs.list_jobs(session=session, kind="test.sleep", status="queued", limit=2)
        assert total == 4 and len(page) == 2
        rest, _ = jobs.list_jobs(
            session=session, kind="test.sleep", status="queued", offset=2, limit=10
        )
        assert {j.id for j in page + rest} == set(ids[1:])
        cancelled, total = jobs.list_jobs(session=session, status=["cancelled"])
        assert [j.id for j in cancelled] == [ids[0]] and total == 1
        with pytest.raises(ValueError, match="unknown job status"):
            jobs.list_jobs(session=session, status="done")


@pytest.mark.redis
def test_enqueue_happens_only_after_commit(
    settings: Settings, session_maker, redis_namespace: str
) -> None:
    """Real Redis: a rolled-back transaction sends nothing; a committed one sends each job
    once, even when enqueue_after_commit is called twice."""
    import redis

    from app.queue import get_queue

    queue_settings = settings.model_copy(
        update={"queue_url": "redis://127.0.0.1:6379/0", "queue_namespace": redis_namespace}
    )
    client = redis.Redis.from_url("redis://127.0.0.1:6379/0")
    queue_key = f"{redis_namespace}:{queue_settings.queue_name}"
    get_queue(queue_settings)  # connects the broker before counting
    with session_maker() as session:
        jobs.create_job(session=session, kind="test.sleep", params={}, settings=queue_settings)
        assert client.llen(queue_key) == 0
        session.rollback()
    assert client.llen(queue_key) == 0
    with session_maker() as session:
        job = jobs.create_job(
            session=session, kind="test.sleep", params={}, settings=queue_settings
        )
        jobs.enqueue_after_commit(session=session, job_id=job.id, settings=queue_settings)
        assert client.llen(queue_key) == 0
        session.commit()
    assert client.llen(queue_key) == 1
    # The rolled-back job left no row.
    with session_maker() as session:
        assert [j.id for j in session.scalars(select(Job)).all()] == [job.id]
    client.close()
