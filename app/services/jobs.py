"""The API's side of a job: creating one for a key (held to its QUOTA_JOBS) and cancelling one,
with the error a client can act on."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from app.config import Settings
from app.jobs import create_job, request_cancel
from app.models import Job
from app.services.errors import ConflictError
from app.services.quotas import check_job_quota


def create_owned_job(
    *,
    session: Session,
    settings: Settings,
    kind: str,
    params: dict[str, Any],
    owner_key_id: str | None,
    dataset_id: str | None = None,
) -> Job:
    """:func:`app.jobs.create_job` for the API key ``owner_key_id`` (None: no key, AUTH=off),
    refused with 429 when the key already has QUOTA_JOBS jobs queued or running."""
    check_job_quota(session=session, settings=settings, owner_key_id=owner_key_id)
    return create_job(
        session=session,
        kind=kind,
        params=params,
        dataset_id=dataset_id,
        settings=settings,
        owner_key_id=owner_key_id,
    )


def cancel_unfinished(*, session: Session, job: Job, label: str) -> Job:
    """The cancel request of the API: 409 for a finished job, else :func:`request_cancel`,
    committed. ``label`` names the job in the message ("reduction", "evaluation")."""
    if job.finished:
        raise ConflictError(
            f"{label} {job.id!r} already {job.status}; only queued or running jobs can be "
            "cancelled",
            field="job_id",
            code="job_finished",
        )
    job = request_cancel(session=session, job=job)
    session.commit()
    return job
