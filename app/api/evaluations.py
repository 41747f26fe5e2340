"""/evaluations: measure what a reduction costs in localization, on uploaded query photos."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Path, Request, Response, UploadFile, status

from app.api.auth import ReadCaller, WriteCaller
from app.api.deps import ReadSessionDep, SessionDep, SettingsDep, StoreDep
from app.api.errors import (
    LOCATION_HEADER,
    cancel_responses,
    error_responses,
    queued_example,
    set_location,
    success_response,
)
from app.api.paging import PAGE_LIMIT_EXAMPLE, LimitQuery, OffsetQuery, StatusQuery, statuses
from app.models import Job
from app.services import evaluations as service
from schemas.evaluations import EvaluationOut, EvaluationPage, EvaluationResult, VersionRef

router = APIRouter(prefix="/evaluations", tags=["evaluations"])

JobIdPath = Annotated[
    str,
    Path(max_length=64, description="The evaluation job's `id`, as `POST /evaluations` answers."),
]
_NOT_FOUND = ("not_found", "no evaluation job with id '7d1f0a3b-...'", "job_id")
_JOB_ID_TOO_LONG = ("invalid_input", "job_id: String should have at most 64 characters", "job_id")
_QUEUED_EXAMPLE = queued_example(EvaluationOut)


def evaluation_out(job: Job) -> EvaluationOut:
    params = job.params or {}
    result = job.result
    return EvaluationOut(
        id=job.id,
        status=job.status,  # type: ignore[arg-type]
        progress=job.progress,
        stage=job.stage,
        attempts=job.attempts,
        cancel_requested=job.cancel_requested,
        versions=[
            VersionRef(database=v["database"], version=v["version"])
            for v in params.get("versions", [])
        ],
        queries=len(params.get("queries", [])),
        places=list(params.get("places", [])),
        ground_truth=bool(params.get("ground_truth")),
        result=EvaluationResult(**result) if result and "evaluations" in result else None,
        error=job.error,  # type: ignore[arg-type]
        created_at=job.created_at,
        started_at=job.started_at,
        finished_at=job.finished_at,
    )


@router.post(
    "",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=EvaluationOut,
    summary="Queue an evaluation",
    responses={
        **success_response(
            EvaluationOut,
            202,
            "The queued job; `Location` is its URL to poll",
            example=_QUEUED_EXAMPLE,
            headers=LOCATION_HEADER,
        ),
        **error_responses(
            404,
            413,
            422,
            examples={
                404: ("not_found", "versions: database 'landmarks' has no version 3", "versions"),
                422: (
                    "invalid_input",
                    "'landmarks:two': expected NAME or NAME:VERSION",
                    "versions",
                ),
            },
        ),
    },
)
def create_evaluation(
    request: Request,
    response: Response,
    session: SessionDep,
    settings: SettingsDep,
    store: StoreDep,
    caller: WriteCaller,
    archive: Annotated[
        UploadFile,
        File(
            description="A zip or tar of query photos in one folder per place (the folder name "
            "is the place each photo should be recognized as); optionally a COLMAP, Bundler or "
            "NVM model whose images include the queries (and database images, by name): the "
            "ground truth for pose errors."
        ),
    ],
    versions: Annotated[
        list[str],
        Form(
            min_length=1,
            description="Versions to evaluate, `NAME:VERSION` (or `NAME` for the latest); "
            "repeat the field or separate by commas to compare several.",
        ),
    ],
    min_registered_inliers: Annotated[
        int, Form(ge=1, le=10_000, description="Pose inliers for a query to count as registered.")
    ] = 12,
) -> EvaluationOut:
    """Check the versions and the archive (the dataset upload's checks: size, zip slip, links,
    member count, every photo decoded), store the queries and queue the job. Poll
    `GET /evaluations/{id}`; the result holds, per version, correctly / wrongly / not localized
    queries, registered poses, pose errors against the ground truth after a similarity
    alignment, query time percentiles and the version's size. Versions are only read."""
    job = service.create_evaluation(
        session=session,
        settings=settings,
        store=store,
        archive=archive.file,
        versions=versions,
        min_registered_inliers=min_registered_inliers,
        owner=caller,
    )
    set_location(request, response, "get_evaluation", job_id=job.id)
    return evaluation_out(job)


@router.get(
    "",
    response_model=EvaluationPage,
    summary="List evaluations",
    responses={
        **success_response(EvaluationPage, description="A page of evaluation jobs, newest first"),
        **error_responses(422, examples={422: PAGE_LIMIT_EXAMPLE}),
    },
)
def list_evaluations(
    session: ReadSessionDep,
    _caller: ReadCaller,
    status: StatusQuery = None,
    limit: LimitQuery = 50,
    offset: OffsetQuery = 0,
) -> EvaluationPage:
    """Evaluation jobs, newest first. Offset pagination: `total` counts every matching job;
    the next page starts at `offset + limit` while that is below `total`."""
    jobs, total = service.list_evaluations(
        session=session, status=statuses(status), offset=offset, limit=limit
    )
    return EvaluationPage(
        items=[evaluation_out(job) for job in jobs], total=total, limit=limit, offset=offset
    )


@router.get(
    "/{job_id}",
    response_model=EvaluationOut,
    summary="Get an evaluation",
    responses={
        **success_response(EvaluationOut),
        **error_responses(404, 422, examples={404: _NOT_FOUND, 422: _JOB_ID_TOO_LONG}),
    },
)
def get_evaluation(
    session: ReadSessionDep, _caller: ReadCaller, job_id: JobIdPath
) -> EvaluationOut:
    """Status, progress, stage, result (measures per version) and error of a job."""
    return evaluation_out(service.get_evaluation(session=session, job_id=job_id))


@router.post(
    "/{job_id}/cancel",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=EvaluationOut,
    summary="Cancel an evaluation",
    responses=cancel_responses(
        EvaluationOut, label="evaluation", not_found=_NOT_FOUND, invalid_id=_JOB_ID_TOO_LONG
    ),
)
def cancel_evaluation(
    request: Request,
    response: Response,
    session: SessionDep,
    caller: WriteCaller,
    job_id: JobIdPath,
) -> EvaluationOut:
    """The owner of the job or an admin cancels it."""
    job = service.cancel_evaluation(session=session, job_id=job_id, caller=caller)
    set_location(request, response, "get_evaluation", job_id=job.id)
    return evaluation_out(job)
