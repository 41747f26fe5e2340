"""/evaluations: measure what a reduction costs in localization, on uploaded query photos."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Query, UploadFile, status

from app.api.auth import ReadCaller, WriteCaller
from app.api.deps import ReadSessionDep, SessionDep, SettingsDep, StoreDep
from app.api.errors import error_responses, success_response
from app.models import Job
from app.services import evaluations as service
from schemas import SQL_INTEGER_MAX, JobStatus
from schemas.evaluations import EvaluationOut, EvaluationPage, EvaluationResult, VersionRef

router = APIRouter(prefix="/evaluations", tags=["evaluations"])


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
        **success_response(EvaluationOut, 202, "The queued job"),
        **error_responses(404, 413, 422),
    },
)
def create_evaluation(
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
    return evaluation_out(
        service.create_evaluation(
            session=session,
            settings=settings,
            store=store,
            archive=archive.file,
            versions=versions,
            min_registered_inliers=min_registered_inliers,
            owner=caller,
        )
    )


@router.get(
    "",
    response_model=EvaluationPage,
    summary="List evaluations",
    responses={**success_response(EvaluationPage), **error_responses(422)},
)
def list_evaluations(
    session: ReadSessionDep,
    _caller: ReadCaller,
    status: Annotated[
        list[JobStatus] | None,
        Query(description="Only jobs with these statuses (repeat the parameter for several)."),
    ] = None,
    limit: Annotated[int, Query(ge=1, le=500, description="Page size.")] = 50,
    offset: Annotated[int, Query(ge=0, le=SQL_INTEGER_MAX, description="Rows to skip.")] = 0,
) -> EvaluationPage:
    jobs, total = service.list_evaluations(
        session=session, status=status, offset=offset, limit=limit
    )
    return EvaluationPage(
        items=[evaluation_out(job) for job in jobs], total=total, limit=limit, offset=offset
    )


@router.get(
    "/{job_id}",
    response_model=EvaluationOut,
    summary="Get an evaluation",
    responses={**success_response(EvaluationOut), **error_responses(404, 422)},
)
def get_evaluation(session: ReadSessionDep, _caller: ReadCaller, job_id: str) -> EvaluationOut:
    """Status, progress, stage, result (measures per version) and error of a job."""
    return evaluation_out(service.get_evaluation(session=session, job_id=job_id))


@router.post(
    "/{job_id}/cancel",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=EvaluationOut,
    summary="Cancel an evaluation",
    responses={**success_response(EvaluationOut, 202), **error_responses(404, 409, 422)},
)
def cancel_evaluation(session: SessionDep, caller: WriteCaller, job_id: str) -> EvaluationOut:
    """The owner of the job or an admin cancels it."""
    return evaluation_out(service.cancel_evaluation(session=session, job_id=job_id, caller=caller))
