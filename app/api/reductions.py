"""/reductions: keyframe selection and point-cloud reduction jobs."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Path, Request, Response, status

from app.api.auth import ReadCaller, WriteCaller
from app.api.deps import ReadSessionDep, SessionDep, SettingsDep
from app.api.errors import (
    LOCATION_HEADER,
    cancel_responses,
    error_responses,
    example_of,
    queued_example,
    set_location,
    success_response,
)
from app.api.paging import PAGE_LIMIT_EXAMPLE, LimitQuery, OffsetQuery, StatusQuery, statuses
from app.models import Job
from app.services import reductions as service
from schemas import (
    ReductionCreate,
    ReductionOut,
    ReductionPage,
    ReductionParams,
    ReductionResult,
)

JobIdPath = Annotated[
    str, Path(max_length=64, description="The reduction job's `id`, as `POST /reductions` answers.")
]
_NOT_FOUND = ("not_found", "no reduction job with id '5f0c2d1e-...'", "job_id")
_JOB_ID_TOO_LONG = ("invalid_input", "job_id: String should have at most 64 characters", "job_id")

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
        params=ReductionParams.model_validate(params.get("params", {})),
        result=(
            ReductionResult.model_validate(
                {
                    "database": result["database"],
                    "version": result["version"],
                    "checksum": result.get("checksum"),
                    "size_bytes": result.get("size_bytes"),
                    "statistics": result.get("statistics", {}),
                }
            )
            if result and "version" in result
            else None
        ),
        error=job.error,  # type: ignore[arg-type]
        created_at=job.created_at,
        started_at=job.started_at,
        finished_at=job.finished_at,
    )


_QUEUED_EXAMPLE = queued_example(ReductionOut)


@router.post(
    "",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=ReductionOut,
    summary="Queue a reduction",
    responses={
        **success_response(
            ReductionOut,
            202,
            "The queued job; `Location` is its URL to poll",
            example=_QUEUED_EXAMPLE,
            headers=LOCATION_HEADER,
        ),
        **error_responses(
            403,
            404,
            409,
            422,
            examples={
                403: (
                    "forbidden",
                    "database 'landmarks' belongs to another key; only its owner or an admin "
                    "may publish into it",
                    "database",
                ),
                404: ("not_found", "no dataset with id '0b6a3f52-...'", "dataset_id"),
                409: (
                    "dataset_not_ready",
                    "dataset '0b6a3f52-...' is running; reductions need an indexed dataset "
                    "(status 'succeeded')",
                    "dataset_id",
                ),
                422: (
                    "invalid_input",
                    "params.cover_number: Input should be greater than or equal to 1",
                    "params.cover_number",
                ),
            },
        ),
    },
)
def create_reduction(
    request: Request,
    response: Response,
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
    `GET /reductions/{job_id}` (the `Location` header); on success `result` names the published
    version."""
    job = service.create_reduction(session=session, settings=settings, spec=spec, owner=caller)
    set_location(request, response, "get_reduction", job_id=job.id)
    return reduction_out(job)


@router.get(
    "",
    response_model=ReductionPage,
    summary="List reductions",
    responses={
        **success_response(
            ReductionPage,
            description="A page of reduction jobs, newest first",
            example={"items": [example_of(ReductionOut)], "total": 1, "limit": 50, "offset": 0},
        ),
        **error_responses(422, examples={422: PAGE_LIMIT_EXAMPLE}),
    },
)
def list_reductions(
    session: ReadSessionDep,
    _caller: ReadCaller,
    status: StatusQuery = None,
    limit: LimitQuery = 50,
    offset: OffsetQuery = 0,
) -> ReductionPage:
    """Reduction jobs, newest first. Offset pagination: `total` counts every matching job; the
    next page starts at `offset + limit` while that is below `total`."""
    jobs, total = service.list_reductions(
        session=session, status=statuses(status), offset=offset, limit=limit
    )
    return ReductionPage(
        items=[reduction_out(job) for job in jobs], total=total, limit=limit, offset=offset
    )


@router.get(
    "/{job_id}",
    response_model=ReductionOut,
    summary="Get a reduction",
    responses={
        **success_response(ReductionOut),
        **error_responses(404, 422, examples={404: _NOT_FOUND, 422: _JOB_ID_TOO_LONG}),
    },
)
def get_reduction(session: ReadSessionDep, _caller: ReadCaller, job_id: JobIdPath) -> ReductionOut:
    """Status, progress, stage, result (database, version, statistics) and error of a job."""
    return reduction_out(service.get_reduction(session=session, job_id=job_id))


@router.post(
    "/{job_id}/cancel",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=ReductionOut,
    summary="Cancel a reduction",
    responses=cancel_responses(
        ReductionOut, label="reduction", not_found=_NOT_FOUND, invalid_id=_JOB_ID_TOO_LONG
    ),
)
def cancel_reduction(
    request: Request,
    response: Response,
    session: SessionDep,
    caller: WriteCaller,
    job_id: JobIdPath,
) -> ReductionOut:
    """The owner of the job or an admin cancels it."""
    job = service.cancel_reduction(session=session, job_id=job_id, caller=caller)
    set_location(request, response, "get_reduction", job_id=job.id)
    return reduction_out(job)
