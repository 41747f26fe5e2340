"""Reduction jobs: validated by the schema, checked against the dataset here, run by workers."""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy.orm import Session

from app.config import Settings
from app.core.errors import InputError
from app.jobs import get_job, list_jobs
from app.models import Job
from app.services.datasets import get_dataset
from app.services.errors import ConflictError, NotFoundError
from app.services.jobs import cancel_unfinished, create_owned_job
from app.services.keys import ANONYMOUS_ADMIN, Caller
from app.services.ownership import require_owner, require_publisher
from app.services.quotas import check_room_left
from schemas import JOB_STATUSES, ReductionCreate

JOB_KIND = "reduction"


def create_reduction(
    *,
    session: Session,
    settings: Settings,
    spec: ReductionCreate,
    owner: Caller = ANONYMOUS_ADMIN,
) -> Job:
    """Add a queued reduction job for an indexed dataset (committed; enqueued after commit).

    The job's params are ``{"database", "dataset_id", "kind", "method", "params"}`` with every
    core parameter filled in (defaults included), so a job row says exactly what ran. The job
    belongs to ``owner``, who must own ``spec.database`` when it exists (403) and have room in
    its QUOTA_BYTES (413) and QUOTA_JOBS (429).
    """
    require_publisher(session=session, name=spec.database, caller=owner)
    check_room_left(session=session, settings=settings, owner=owner)
    dataset = get_dataset(session=session, dataset_id=spec.dataset_id, field="dataset_id")
    if dataset.status != "succeeded":
        raise ConflictError(
            f"dataset {dataset.id!r} is {dataset.status}; reductions need an indexed dataset "
            "(status 'succeeded')",
            field="dataset_id",
            code="dataset_not_ready",
        )
    if spec.kind in ("points", "both") and not dataset.points:
        raise InputError(
            f"kind {spec.kind!r} reduces the 3D points of an SfM model, and dataset "
            f"{dataset.id!r} has none; upload the photos with a COLMAP, Bundler or NVM model, "
            "or use kind 'keyframes'",
            field="kind",
        )
    covisibility = spec.kind in ("keyframes", "both") and spec.params.graph == "covisibility"
    if covisibility and not dataset.points:
        raise InputError(
            f"graph 'covisibility' counts the 3D points images share, and dataset "
            f"{dataset.id!r} has no SfM model; upload the photos with a COLMAP, Bundler or "
            "NVM model, or use graph 'tfidf'",
            field="params.graph",
        )
    job = create_owned_job(
        session=session,
        kind=JOB_KIND,
        params={
            "database": spec.database,
            "dataset_id": dataset.id,
            "kind": spec.kind,
            "method": spec.method,
            "params": spec.params.model_dump(),
        },
        dataset_id=dataset.id,
        settings=settings,
        owner_key_id=owner.key_id,
    )
    session.commit()
    return job


def get_reduction(*, session: Session, job_id: str) -> Job:
    job = get_job(session=session, job_id=job_id, kind=JOB_KIND)
    if job is None:
        raise NotFoundError(f"no reduction job with id {job_id!r}", field="job_id")
    return job


def list_reductions(
    *, session: Session, status: Sequence[str] | None, offset: int, limit: int
) -> tuple[list[Job], int]:
    unknown = sorted(set(status or ()) - set(JOB_STATUSES))
    if unknown:
        raise InputError(
            f"unknown status {unknown}; accepted: {', '.join(JOB_STATUSES)}", field="status"
        )
    return list_jobs(
        session=session,
        kind=JOB_KIND,
        status=list(status) if status else None,
        offset=offset,
        limit=limit,
    )


def cancel_reduction(*, session: Session, job_id: str, caller: Caller = ANONYMOUS_ADMIN) -> Job:
    """Cancel a queued job at once, or ask a running one to stop (its worker stops the core
    through should_stop). A finished job cannot be cancelled (409); another key's job only by
    an admin (403)."""
    job = get_reduction(session=session, job_id=job_id)
    require_owner(
        caller, job.owner_key_id, what=f"reduction {job.id!r}", action="cancel it", field="job_id"
    )
    return cancel_unfinished(session=session, job=job, label="reduction")
