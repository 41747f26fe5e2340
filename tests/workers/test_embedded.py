"""The embedded worker pool of `slimloc serve`: real worker processes claiming jobs from
SQLite and PostgreSQL, a worker SIGKILLed mid-job, the pool restarted with jobs queued, and
two publishes into one database name finishing together."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

from sqlalchemy import select

import tests.workers.handlers  # noqa: F401 -- registers the test.* kinds in this process
from app import jobs
from app.config import Settings
from app.models import Job, Version
from app.store import MANIFEST, ArtifactStore, content_checksum
from workers.queue import start_embedded_workers


def _create_many(session_maker, settings: Settings, specs: list[tuple[str, dict]]) -> list[str]:  # type: ignore[no-untyped-def]
    with session_maker() as session:
        ids = [
            jobs.create_job(session=session, kind=kind, params=params, settings=settings).id
            for kind, params in specs
        ]
        session.commit()
    return ids


def _wait_finished(session_maker, ids: list[str], timeout: float = 60) -> list[Job]:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while True:
        with session_maker() as session:
            rows = session.scalars(select(Job).where(Job.id.in_(ids))).all()
        if all(row.finished for row in rows):
            return sorted(rows, key=lambda row: ids.index(row.id))
        if time.monotonic() > deadline:
            states = {row.id[:8]: (row.status, row.stage) for row in rows}
            raise AssertionError(f"jobs not finished after {timeout} s: {states}")
        time.sleep(0.1)


def test_pool_runs_queued_jobs_on_several_processes(settings: Settings, session_maker) -> None:
    ids = _create_many(session_maker, settings, [("test.sleep", {"seconds": 0.5})] * 6)
    pool = start_embedded_workers(settings)
    try:
        rows = _wait_finished(session_maker, ids)
    finally:
        pool.stop()
    assert [row.status for row in rows] == ["succeeded"] * 6
    assert all(row.attempts == 1 for row in rows)
    # Both worker processes took jobs, and none of them is this process.
    workers = {row.worker for row in rows}
    assert len(workers) == 2 and jobs.worker_identity() not in workers


def test_sigkilled_worker_is_replaced_and_its_job_finishes(
    settings: Settings, session_maker, tmp_path: Path
) -> None:
    marker = tmp_path / "started"
    [job_id] = _create_many(
        session_maker, settings, [("test.sleep", {"seconds": 1.5, "marker": str(marker)})]
    )
    pool = start_embedded_workers(settings, processes=1)
    try:
        deadline = time.monotonic() + 30
        while not marker.exists():
            assert time.monotonic() < deadline, "job never started"
            time.sleep(0.05)
        with session_maker() as session:
            victim = session.get(Job, job_id).worker
        victim_pid = int(victim.rsplit(":", 1)[1])
        assert victim_pid in pool.pids
        os.kill(victim_pid, signal.SIGKILL)
        [row] = _wait_finished(session_maker, [job_id])
        assert pool.restarts == 1
    finally:
        pool.stop()
    assert row.status == "succeeded"
    assert row.attempts == 2
    assert row.worker != victim


def test_pool_restart_with_jobs_queued_finishes_them_all(settings: Settings, session_maker) -> None:
    """The API (and its pool) stops while jobs are running and queued; the next start runs
    every one of them exactly to success."""
    ids = _create_many(session_maker, settings, [("test.sleep", {"seconds": 0.6})] * 5)
    pool = start_embedded_workers(settings)
    deadline = time.monotonic() + 30
    while True:
        with session_maker() as session:
            running = session.scalars(select(Job).where(Job.status == "running")).all()
        if running:
            break
        assert time.monotonic() < deadline, "no job started"
        time.sleep(0.05)
    pool.stop()
    with session_maker() as session:
        statuses = [session.get(Job, job_id).status for job_id in ids]
    # Stopped workers hand their running jobs back: nothing is left running.
    assert "running" not in statuses
    assert "queued" in statuses
    pool = start_embedded_workers(settings)
    try:
        rows = _wait_finished(session_maker, ids)
    finally:
        pool.stop()
    assert [row.status for row in rows] == ["succeeded"] * 5


def test_two_publishes_finishing_together_get_consecutive_versions(
    settings: Settings, session_maker, tmp_path: Path
) -> None:
    barrier = tmp_path / "barrier"
    barrier.mkdir()
    common = {"database": "shared", "kind": "keyframes", "method": "greedy", "files": 20}
    specs = [
        ("test.publish", {**common, "payload": payload, "barrier": str(barrier), "parties": 2})
        for payload in ("first", "second")
    ]
    ids = _create_many(session_maker, settings, specs)
    pool = start_embedded_workers(settings)
    try:
        rows = _wait_finished(session_maker, ids)
    finally:
        pool.stop()
    assert [row.status for row in rows] == ["succeeded", "succeeded"]
    assert sorted(row.result["version"] for row in rows) == [1, 2]
    store = ArtifactStore(settings.artifacts_dir)
    with session_maker() as session:
        versions = session.scalars(select(Version).where(Version.name == "shared")).all()
    assert sorted(v.version for v in versions) == [1, 2]
    payloads = set()
    for version in versions:
        path = store.version_path("shared", version.version)
        manifest = store.read_manifest("shared", version.version)
        files = sorted(p.name for p in path.iterdir())
        assert files == sorted([MANIFEST] + [f"part-{i}.bin" for i in range(20)])
        payload = manifest["statistics"]["payload"]
        # Each version holds exactly one job's files, complete.
        assert all(
            (path / f"part-{i}.bin").read_bytes() == (payload * 1000).encode() for i in range(20)
        )
        assert content_checksum(path) == (version.checksum, version.size_bytes)
        assert manifest["checksum"] == version.checksum and manifest["version"] == version.version
        payloads.add(payload)
    assert payloads == {"first", "second"}
