"""The API's side of a job: cancelling one, with the error a client can act on."""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.jobs import request_cancel
from app.models import Job
from app.services.errors import ConflictError


def cancel_unfinished(*, session: Session, job: Job, label: str) -> Job:
    """The cancel request of the API: 409 for a finished job, else :func:`request_cancel`,
    committed. ``label`` names the job in the message ("reduction", "evaluation")."""
    if job.finished:
        raise ConflictError(
            f"{label} {job.id!r} already {job.status}; only queued or running jobs can be "
            "cancelled",
            field="id",
            code="job_finished",
        )
    job = request_cancel(session=session, job=job)
    session.commit()
    return job
