"""/reductions: keyframe selection and point-cloud reduction jobs."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Query, status

from app.api.auth import ReadCaller, WriteCaller
from app.api.deps import ReadSessionDep, SessionDep, SettingsDep
from app.api.errors import error_responses, example_of, success_response
from app.models import Job
from app.services import reductions as service
from schemas import (
    SQL_INTEGER_MAX,
    JobStatus,
    ReductionCreate,
    ReductionOut,
    ReductionPage,
    ReductionResult,
)

router = APIRouter(prefix="/reductions", tags=["reductions"])


def reduction_out(job: Job) -> ReductionOut:
    params = job.params or {}
    result = job.result
    return ReductionOut(
        id=job.id,
        status=job.status,  # type: ignore[arg-type]
        progress=job.progress,
        stage=job.stage,
        attempts=job.attempts,
        cancel_requested=job.cancel_requested,
        dataset_id=job.dataset_id,
        database=params.get("database", ""),
        kind=params.get("kind", "keyframes"),
        method=params.get("method", "greedy"),
        params=params.get("params", {}),
        result=(
            ReductionResult(
                database=result["database"],
                version=result["version"],
                checksum=result.get("checksum"),
                size_bytes=result.get("size_bytes"),
                statistics=result.get("statistics", {}),
            )
            if result and "version" in result
            else None
        ),
        error=job.error,  # type: ignore[arg-type]
        created_at=job.created_at,
        started_at=job.started_at,
        finished_at=job.finished_at,
    )


_QUEUED_EXAMPLE = {
    **example_of(ReductionOut),
    "status": "queued",
    "progress": 0.0,
    "stage": "queued",
    "attempts": 0,
    "result": None,
    "started_at": None,
    "finished_at": None,
}


@router.post(
    "",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=ReductionOut,
    summary="Queue a reduction",
    responses={
        202: {
            "description": "The queued job",
            "content": {"application/json": {"example": _QUEUED_EXAMPLE}},
        },
        **error_responses(404, 409, 422),
    },
)
def create_reduction(
    session: SessionDep,
    settings: SettingsDep,
    caller: WriteCaller,
    spec: Annotated[
        ReductionCreate,
        Body(
            openapi_examples={
                "keyframes-ilp": {
                    "summary": "Keyframes by ILP",
                    "value": example_of(ReductionCreate),
                },
                "points-greedy": {
                    "summary": "Points by greedy K-cover, b = 30, visibility weights",
                    "value": {
                        "dataset_id": example_of(ReductionCreate)["dataset_id"],
                        "database": "landmarks",
                        "kind": "points",
                        "method": "greedy",
                        "params": {"min_points": 30, "weights": "visibility"},
                    },
                },
            }
        ),
    ],
) -> ReductionOut:
    """Queue a reduction of an indexed dataset into a new version of `database`. Poll
    `GET /reductions/{id}`; on success `result` names the published version."""
    return reduction_out(
        service.create_reduction(session=session, settings=settings, spec=spec, owner=caller)
    )


@router.get(
    "",
    response_model=ReductionPage,
    summary="List reductions",
    responses={
        200: {
            "description": "A page of reduction jobs, newest first",
            "content": {
                "application/json": {
                    "example": {
                        "items": [example_of(ReductionOut)],
                        "total": 1,
                        "limit": 50,
                        "offset": 0,
                    }
                }
            },
        },
        **error_responses(422),
    },
)
def list_reductions(
    session: ReadSessionDep,
    _caller: ReadCaller,
    status: Annotated[
        list[JobStatus] | None,
        Query(description="Only jobs with these statuses (repeat the parameter for several)."),
    ] = None,
    limit: Annotated[int, Query(ge=1, le=500, description="Page size.")] = 50,
    offset: Annotated[int, Query(ge=0, le=SQL_INTEGER_MAX, description="Rows to skip.")] = 0,
) -> ReductionPage:
    """Offset pagination: `total` counts every matching job; the next page starts at
    `offset + limit` while that is below `total`."""
    jobs, total = service.list_reductions(
        session=session, status=status, offset=offset, limit=limit
    )
    return ReductionPage(
        items=[reduction_out(job) for job in jobs], total=total, limit=limit, offset=offset
    )


@router.get(
    "/{job_id}",
    response_model=ReductionOut,
    summary="Get a reduction",
    responses={**success_response(ReductionOut), **error_responses(404, 422)},
)
def get_reduction(session: ReadSessionDep, _caller: ReadCaller, job_id: str) -> ReductionOut:
    """Status, progress, stage, result (database, version, statistics) and error of a job."""
    return reduction_out(service.get_reduction(session=session, job_id=job_id))


@router.post(
    "/{job_id}/cancel",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=ReductionOut,
    summary="Cancel a reduction",
    responses={
        202: {
            "description": "A queued job is cancelled at once; a running one has "
            "`cancel_requested` set and stops shortly",
            "content": {
                "application/json": {
                    "example": {
                        **_QUEUED_EXAMPLE,
                        "status": "cancelled",
                        "stage": "cancelled",
                        "cancel_requested": True,
                        "error": {
                            "code": "cancelled",
                            "message": "cancelled before it started",
                            "field": None,
                        },
                    }
                }
            },
        },
        **error_responses(404, 409, 422),
    },
)
def cancel_reduction(session: SessionDep, caller: WriteCaller, job_id: str) -> ReductionOut:
    """The owner of the job or an admin cancels it."""
    return reduction_out(service.cancel_reduction(session=session, job_id=job_id, caller=caller))
