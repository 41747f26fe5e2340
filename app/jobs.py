r"""The job lifecycle, as SQL state transitions on the job row (the one truth about a job).

::

    queued --claim--> running --succeeded/failed--> (finished)
      |                 |  \--cancel_requested--> cancelled
      |                 \--heartbeat older than stale_after_s--> queued (attempts left) | failed
      \--cancel--> cancelled

Every transition is one conditional ``UPDATE ... WHERE status = ...`` so two processes racing
for the same job (two workers claiming it, a worker finishing while the API cancels, recovery
while a late heartbeat arrives) cannot both win. Queues only carry job ids and are told after
the transaction that created the row commits (:func:`enqueue_after_commit`), so a worker never
sees a job that a rolled-back request created.

Request-side functions (:func:`create_job`, :func:`request_cancel`) change the session and let
the caller commit; worker-side functions commit themselves.

This module is the one place that changes a job row. The services (API side) and the workers
both call it; below it is only the queue interface (:mod:`app.queue`), and it imports no
service and no worker code.
"""

from __future__ import annotations

import logging
import os
import socket
from collections.abc import Callable, Sequence
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import and_, event, func, or_, select, update
from sqlalchemy.orm import Session

from app import metrics
from app.config import Settings, get_settings
from app.models import FINISHED_STATUSES, JOB_STATUSES, Dataset, Job, utcnow
from app.queue import JobQueue, get_queue
from app.store import ArtifactStore, process_exists, staging_owner

_PENDING_KEY = "slimloc_pending_enqueue"
_LISTENERS_KEY = "slimloc_enqueue_listeners"
logger = logging.getLogger(__name__)


class JobCancelled(Exception):  # noqa: N818 -- a signal, not an error
    """Raised by a job handler (or a core, via should_stop) to end its job as cancelled."""


def worker_identity() -> str:
    """``host:pid`` of this process, written to ``Job.worker`` by the process that runs a job."""
    return f"{socket.gethostname()}:{os.getpid()}"


# --------------------------------------------------------------------------- request side


def create_job(
    *,
    session: Session,
    kind: str,
    params: dict[str, Any],
    dataset_id: str | None = None,
    max_attempts: int | None = None,
    settings: Settings | None = None,
    enqueue: bool = True,
    owner_key_id: str | None = None,
) -> Job:
    """Add a queued job row (flushed, not committed) and, unless ``enqueue=False``, arrange for
    it to be enqueued once the caller's transaction commits. ``owner_key_id`` is the API key
    the job belongs to (the API holds it to QUOTA_JOBS first: app.services.jobs)."""
    # Kinds beyond JOB_KINDS are plugins (JOB_HANDLER_MODULES register them with the workers);
    # a kind no worker knows fails with "unknown_job_kind" when it runs.
    if not kind or len(kind) > 32:
        raise ValueError(f"job kind must be 1-32 characters, got {kind!r}")
    settings = settings or get_settings()
    job = Job(
        kind=kind,
        status="queued",
        progress=0.0,
        stage="queued",
        attempts=0,
        max_attempts=max_attempts or settings.max_attempts,
        cancel_requested=False,
        params=params,
        dataset_id=dataset_id,
        owner_key_id=owner_key_id,
        created_at=utcnow(),
    )
    session.add(job)
    session.flush()
    _after_commit(session, ("submitted", job.id), lambda: metrics.job_submitted(kind))
    if enqueue:
        enqueue_after_commit(session=session, job_id=job.id, settings=settings)
    return job


def enqueue_after_commit(
    *,
    session: Session,
    job_id: str,
    settings: Settings | None = None,
    queue: JobQueue | None = None,
) -> None:
    """Enqueue ``job_id`` when ``session``'s transaction commits; forget it on rollback.

    Calling it twice for one job in one transaction enqueues it once.
    """
    target = queue if queue is not None else get_queue(settings or get_settings())

    def send() -> None:
        try:
            target.enqueue(job_id)
        except Exception:
            # The row is committed and stays queued: the workers' recovery loop
            # (requeue_lost_queued) sends it again once the queue is reachable.
            logger.exception("could not enqueue job %s", job_id)

    _after_commit(session, ("enqueue", job_id), send)


def _after_commit(session: Session, key: tuple[str, str], action: Callable[[], None]) -> None:
    """Run ``action`` once ``session``'s transaction commits (once per ``key``); forget it on
    rollback. Actions are what must not happen for a transaction that rolls back: telling the
    queue, counting a job in the metrics."""
    if _LISTENERS_KEY not in session.info:

        @event.listens_for(session, "after_commit")
        def _run(committed: Session) -> None:
            for pending in committed.info.pop(_PENDING_KEY, {}).values():
                pending()

        @event.listens_for(session, "after_soft_rollback")
        def _forget(rolled_back: Session, _transaction: Any) -> None:
            if not rolled_back.in_transaction():
                rolled_back.info.pop(_PENDING_KEY, None)

        session.info[_LISTENERS_KEY] = (_run, _forget)
    session.info.setdefault(_PENDING_KEY, {})[key] = action


def _count_finished_after_commit(session: Session, job_id: str) -> None:
    """Count the end of ``job_id`` (just written in this transaction) once it commits."""
    row = session.execute(
        select(Job.kind, Job.status, Job.started_at, Job.finished_at, Job.result).where(
            Job.id == job_id
        )
    ).one_or_none()
    if row is None:
        return
    kind, status, started_at, finished_at, result = row
    _after_commit(
        session,
        ("finished", job_id),
        lambda: metrics.job_finished(
            kind=kind, status=status, started_at=started_at, finished_at=finished_at, result=result
        ),
    )


def _sync_dataset(session: Session, job_id: str) -> None:
    """An index job's status is its dataset's status."""
    job = session.get(Job, job_id, populate_existing=True)
    if job is None or job.kind != "index" or job.dataset_id is None:
        return
    dataset = session.get(Dataset, job.dataset_id)
    if dataset is not None and dataset.status != job.status:
        dataset.status = job.status
        if job.status == "failed" and job.error:
            detail = {k: job.error[k] for k in ("code", "message", "field") if k in job.error}
            dataset.errors = [*list(dataset.errors or []), detail]


def request_cancel(*, session: Session, job: Job) -> Job:
    """Cancel ``job``: a queued job is cancelled at once; a running one gets
    ``cancel_requested`` and its supervisor stops it (the core's should_stop, then a kill after
    ``cancel_grace_s``). A finished job is returned unchanged. The caller commits."""
    now = utcnow()
    cancelled = session.execute(
        update(Job)
        .where(Job.id == job.id, Job.status == "queued")
        .values(
            status="cancelled",
            cancel_requested=True,
            stage="cancelled",
            finished_at=now,
            error={"code": "cancelled", "message": "cancelled before it started"},
        )
        .execution_options(synchronize_session=False)
    ).rowcount
    if cancelled:
        _count_finished_after_commit(session, job.id)
    else:
        session.execute(
            update(Job)
            .where(Job.id == job.id, Job.status == "running")
            .values(cancel_requested=True)
            .execution_options(synchronize_session=False)
        )
    session.flush()
    session.refresh(job)
    _sync_dataset(session, job.id)
    return job


def count_unfinished(*, session: Session) -> dict[tuple[str, str], int]:
    """Queued and running jobs by ``(kind, status)`` (the queue depth in the metrics)."""
    rows = session.execute(
        select(Job.kind, Job.status, func.count())
        .where(Job.status.in_(("queued", "running")))
        .group_by(Job.kind, Job.status)
    ).all()
    return {(kind, status): int(count) for kind, status, count in rows}


def get_job(*, session: Session, job_id: str, kind: str | None = None) -> Job | None:
    job = session.get(Job, job_id)
    if job is None or (kind is not None and job.kind != kind):
        return None
    return job


def list_jobs(
    *,
    session: Session,
    kind: str | None = None,
    status: str | Sequence[str] | None = None,
    offset: int = 0,
    limit: int = 50,
) -> tuple[list[Job], int]:
    """Jobs newest first, filtered by kind and status; returns ``(page, total)``."""
    conditions = []
    if kind is not None:
        conditions.append(Job.kind == kind)
    if status is not None:
        statuses = [status] if isinstance(status, str) else list(status)
        unknown = sorted(set(statuses) - set(JOB_STATUSES))
        if unknown:
            raise ValueError(f"unknown job status {unknown}; accepted: {', '.join(JOB_STATUSES)}")
        conditions.append(Job.status.in_(statuses))
    total = session.scalar(select(func.count()).select_from(Job).where(*conditions)) or 0
    page = session.scalars(
        select(Job)
        .where(*conditions)
        .order_by(Job.created_at.desc(), Job.id)
        .offset(max(offset, 0))
        .limit(max(limit, 0))
    ).all()
    return list(page), int(total)


# --------------------------------------------------------------------------- worker side


def claim_job(
    *, session: Session, job_id: str, worker: str, stale_before: datetime | None = None
) -> bool:
    """Atomically take ``job_id`` for ``worker``: a queued job or, given ``stale_before``, a
    running one whose heartbeat is older than that (its process died) with attempts left.
    Commits."""
    now = utcnow()
    claimable: Any = Job.status == "queued"
    if stale_before is not None:
        claimable = or_(
            claimable,
            and_(
                Job.status == "running",
                Job.heartbeat_at < stale_before,
                Job.attempts < Job.max_attempts,
            ),
        )
    claimed = session.execute(
        update(Job)
        .where(Job.id == job_id, claimable, Job.cancel_requested.is_(False))
        .values(
            status="running",
            attempts=Job.attempts + 1,
            worker=worker,
            heartbeat_at=now,
            started_at=func.coalesce(Job.started_at, now),
            stage="starting",
            error=None,
        )
        .execution_options(synchronize_session=False)
    ).rowcount
    if claimed:
        _sync_dataset(session, job_id)
    session.commit()
    return bool(claimed)


def claim_next_job(
    *, session: Session, worker: str, kinds: Sequence[str] | None = None
) -> str | None:
    """Claim the oldest queued job (embedded workers). PostgreSQL skips rows another worker has
    locked (SKIP LOCKED); SQLite serializes writers (BEGIN IMMEDIATE). Commits."""
    query = select(Job.id).where(Job.status == "queued", Job.cancel_requested.is_(False))
    if kinds:
        query = query.where(Job.kind.in_(list(kinds)))
    query = query.order_by(Job.created_at, Job.id).limit(1)
    if session.get_bind().dialect.name == "postgresql":
        query = query.with_for_update(skip_locked=True)
    job_id = session.scalar(query)
    if job_id is None:
        session.commit()
        return None
    if claim_job(session=session, job_id=job_id, worker=worker):
        return job_id
    return None


def heartbeat(
    *, session: Session, job_id: str, worker: str, progress: float | None, stage: str | None
) -> tuple[bool, bool]:
    """Refresh the heartbeat (and progress) of a job this worker runs. Commits.

    Returns ``(still_owned, cancel_requested)``; ``still_owned`` is false when the job was
    recovered and taken by another process, which then owns it.
    """
    values: dict[str, Any] = {"heartbeat_at": utcnow()}
    if progress is not None:
        values["progress"] = min(max(float(progress), 0.0), 1.0)
    if stage is not None:
        values["stage"] = stage[:255]
    owned = session.execute(
        update(Job)
        .where(Job.id == job_id, Job.worker == worker, Job.status == "running")
        .values(**values)
        .execution_options(synchronize_session=False)
    ).rowcount
    cancel = bool(session.scalar(select(Job.cancel_requested).where(Job.id == job_id)))
    session.commit()
    return bool(owned), cancel


def finish_job(
    *,
    session: Session,
    job_id: str,
    worker: str,
    status: str,
    result: dict[str, Any] | None = None,
    error: dict[str, Any] | None = None,
    commit: bool = True,
) -> bool:
    """Record the end of a job this worker owns; false (nothing written) when it lost it."""
    if status not in FINISHED_STATUSES:
        raise ValueError(f"not a final status: {status!r}")
    values: dict[str, Any] = {
        "status": status,
        "finished_at": utcnow(),
        "heartbeat_at": utcnow(),
        "stage": status,
        "result": result,
        "error": error,
    }
    if status == "succeeded":
        values["progress"] = 1.0
    done = session.execute(
        update(Job)
        .where(Job.id == job_id, Job.worker == worker, Job.status == "running")
        .values(**values)
        .execution_options(synchronize_session=False)
    ).rowcount
    if done:
        _sync_dataset(session, job_id)
        _count_finished_after_commit(session, job_id)
    if commit:
        session.commit()
    return bool(done)


def release_job(*, session: Session, job_id: str, worker: str) -> bool:
    """Give a running job back to the queue without counting the attempt (graceful shutdown of
    its worker). Commits; the caller re-enqueues it."""
    released = session.execute(
        update(Job)
        .where(Job.id == job_id, Job.worker == worker, Job.status == "running")
        .values(
            status="queued",
            worker=None,
            attempts=Job.attempts - 1,
            stage="queued (worker shut down)",
            progress=0.0,
        )
        .execution_options(synchronize_session=False)
    ).rowcount
    if released:
        _sync_dataset(session, job_id)
    session.commit()
    return bool(released)


def _recover(session: Session, settings: Settings, condition: Any) -> int:
    """Requeue (attempts left) or fail (none left) the running jobs matching ``condition``,
    each by a conditional UPDATE; a cancel-requested one becomes cancelled. Commits and
    enqueues the requeued ones."""
    candidates = session.execute(
        select(Job.id, Job.attempts, Job.max_attempts, Job.cancel_requested, Job.worker).where(
            Job.status == "running", condition
        )
    ).all()
    now = utcnow()
    requeued: list[str] = []
    recovered = 0
    dead_workers: set[str] = set()
    for job_id, attempts, max_attempts, cancel_requested, worker in candidates:
        still = [Job.id == job_id, Job.status == "running", condition]
        lost = f"its worker {worker} stopped heartbeating"
        if cancel_requested:
            values: dict[str, Any] = {
                "status": "cancelled",
                "stage": "cancelled",
                "finished_at": now,
                "error": {"code": "cancelled", "message": f"cancelled ({lost})"},
            }
        elif attempts < max_attempts:
            values = {"status": "queued", "worker": None, "stage": f"requeued: {lost}"}
        else:
            values = {
                "status": "failed",
                "stage": "failed",
                "finished_at": now,
                "error": {
                    "code": "worker_lost",
                    "message": f"{lost} on attempt {attempts} of {max_attempts}",
                },
            }
        changed = session.execute(
            update(Job).where(*still).values(**values).execution_options(synchronize_session=False)
        ).rowcount
        if changed:
            recovered += 1
            _sync_dataset(session, job_id)
            if worker:
                dead_workers.add(worker)
            if values["status"] == "queued":
                requeued.append(job_id)
            else:
                _count_finished_after_commit(session, job_id)
    for job_id in requeued:
        enqueue_after_commit(session=session, job_id=job_id, settings=settings)
    session.commit()
    for worker in sorted(dead_workers):
        remove_staging_of_worker(settings=settings, worker=worker)
    return recovered


def remove_staging_of_worker(*, settings: Settings, worker: str) -> int:
    """Remove the work in progress (``.staging``) of a dead worker ``host:pid``."""
    host, _, pid = worker.rpartition(":")
    if not pid.isdigit():
        return 0
    if host == socket.gethostname() and process_exists(int(pid)):
        return 0  # stale but alive (a long database outage): its work is still its own
    try:
        return ArtifactStore(settings.artifacts_dir).remove_staging_of(
            staging_owner(int(pid), host)
        )
    except OSError:
        logger.exception("could not remove the staging folders of %s", worker)
        return 0


def stale_cutoff(settings: Settings) -> datetime:
    return utcnow() - timedelta(seconds=settings.stale_after_s)


def recover_stale_jobs(*, session: Session, settings: Settings) -> int:
    """Recover running jobs whose heartbeat is older than ``stale_after_s`` (their process
    died): requeue if attempts remain, else fail. Called on API start-up and periodically by
    every worker. Commits; returns how many jobs it recovered."""
    cutoff = stale_cutoff(settings)
    condition = or_(
        Job.heartbeat_at < cutoff, and_(Job.heartbeat_at.is_(None), Job.created_at < cutoff)
    )
    return _recover(session, settings, condition)


def recover_jobs_of_worker(*, session: Session, settings: Settings, worker: str) -> int:
    """Recover at once the running jobs of a worker process known to be dead (the embedded
    pool saw it exit), without waiting for its heartbeat to go stale, and remove its staging
    folders."""
    recovered = _recover(session, settings, Job.worker == worker)
    remove_staging_of_worker(settings=settings, worker=worker)
    return recovered


def requeue_lost_queued(
    *, session: Session, settings: Settings, queue: JobQueue | None = None
) -> int:
    """Re-send the queued jobs whose message is lost: no message for them waits, is delayed or
    is being processed in the queue (Redis was down when their row committed, was restarted
    without persistence, or dead-lettered it). Rows younger than ``enqueue_grace_s`` are left
    alone (their enqueue-after-commit may still be on its way); a duplicate that slips through
    is harmless, claims being atomic. The embedded queue loses nothing: returns 0. Commits."""
    queue = queue or get_queue(settings)
    cutoff = utcnow() - timedelta(seconds=settings.enqueue_grace_s)
    # The rows first, then the queue: a message that lands in between is seen.
    job_ids = session.scalars(
        select(Job.id)
        .where(Job.status == "queued", Job.created_at < cutoff)
        .order_by(Job.created_at)
    ).all()
    session.commit()
    if not job_ids:
        return 0
    pending = queue.pending_job_ids()
    if pending is None:
        return 0
    lost = [job_id for job_id in job_ids if job_id not in pending]
    for job_id in lost:
        queue.enqueue(job_id)
    if lost:
        logger.warning("re-sent %d queued job(s) whose message was lost", len(lost))
    return len(lost)


def reconcile(*, session: Session, settings: Settings) -> dict[str, int]:
    """One pass of the workers' recovery loop (every ``recovery_interval_s``): recover the jobs
    of dead workers, remove this host's dead processes' staging folders, re-send queued jobs
    whose message was lost. Each part runs even when another fails (logged); returns counts."""
    done: dict[str, int] = {}
    steps = (
        ("recovered", lambda: recover_stale_jobs(session=session, settings=settings)),
        ("staging_removed", lambda: ArtifactStore(settings.artifacts_dir).remove_dead_staging()),
        ("requeued", lambda: requeue_lost_queued(session=session, settings=settings)),
    )
    for name, step in steps:
        try:
            done[name] = step()
        except Exception:
            session.rollback()
            logger.exception("recovery step %r failed", name)
    return done
