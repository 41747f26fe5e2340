"""/datasets: upload photos (and a model) as an archive; indexing runs as a job."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Path, Request, Response, UploadFile, status

from app.api.auth import ReadCaller, WriteCaller
from app.api.deps import ReadSessionDep, SessionDep, SettingsDep, StoreDep
from app.api.errors import LOCATION_HEADER, error_responses, set_location, success_response
from app.api.paging import PAGE_LIMIT_EXAMPLE, LimitQuery, OffsetQuery, StatusQuery, statuses
from app.models import Dataset, Job
from app.services import datasets as service
from app.services import deletion
from schemas import DatasetOut, DatasetPage, ErrorDetail, PlaceOut

router = APIRouter(prefix="/datasets", tags=["datasets"])

DatasetIdPath = Annotated[
    str, Path(max_length=64, description="The dataset's `id`, as `POST /datasets` answers.")
]
_NOT_FOUND = ("not_found", "no dataset with id '0b6a3f52-...'", "dataset_id")
_ID_TOO_LONG = (
    "invalid_input",
    "dataset_id: String should have at most 64 characters",
    "dataset_id",
)


def _places(dataset: Dataset) -> list[PlaceOut]:
    # Entries are {"name", "images"} from the upload, or place names once indexed.
    counts = (dataset.info or {}).get("place_images", {})
    places = []
    for entry in dataset.places or []:
        if isinstance(entry, dict):
            places.append(PlaceOut(name=entry["name"], images=int(entry.get("images", 0))))
        else:
            places.append(PlaceOut(name=str(entry), images=int(counts.get(str(entry), 0))))
    return places


def _errors(dataset: Dataset) -> list[ErrorDetail]:
    errors = []
    for entry in dataset.errors or []:
        if isinstance(entry, dict):
            errors.append(
                ErrorDetail(
                    code=str(entry.get("code", "index_failed")),
                    message=str(entry.get("message", "")),
                    field=entry.get("field"),
                )
            )
        else:
            errors.append(ErrorDetail(code="index_failed", message=str(entry)))
    return errors


def dataset_out(dataset: Dataset, job: Job | None) -> DatasetOut:
    model_format = (dataset.info or {}).get("model_format")
    return DatasetOut(
        id=dataset.id,
        name=dataset.name,
        status=dataset.status,  # type: ignore[arg-type]
        progress=job.progress if job is not None else 0.0,
        stage=job.stage if job is not None else None,
        job_id=dataset.index_job_id,
        images=dataset.images,
        places=_places(dataset),
        model_format=model_format,
        points=dataset.points if model_format and dataset.status == "succeeded" else None,
        errors=_errors(dataset),
        created_at=dataset.created_at,
    )


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=DatasetOut,
    summary="Upload a dataset",
    responses={
        **success_response(
            DatasetOut,
            201,
            "The dataset; its index job is queued. `Location` is its URL to poll",
            example={
                **DatasetOut.model_config["json_schema_extra"]["examples"][0],
                "status": "queued",
                "progress": 0.0,
                "stage": "queued",
                "points": None,
            },
            headers=LOCATION_HEADER,
        ),
        **error_responses(
            413,
            422,
            examples={
                422: (
                    "unsafe_archive",
                    "archive member '../x.jpg' leaves the archive's folder ('..'); members "
                    "must stay inside it",
                    "archive",
                )
            },
        ),
    },
)
def create_dataset(
    request: Request,
    response: Response,
    session: SessionDep,
    settings: SettingsDep,
    store: StoreDep,
    caller: WriteCaller,
    archive: Annotated[
        UploadFile,
        File(
            description="A zip or tar (.tar, .tar.gz, .tar.bz2, .tar.xz) of one folder per "
            "place with its photos; optionally a COLMAP model folder (cameras, images, points3D "
            "as .bin or .txt, with its database.db), a Bundler bundle.out with its image list, "
            "or an .nvm file."
        ),
    ],
    name: Annotated[str, Form(min_length=1, max_length=255, description="A name for people.")],
    vocab_size: Annotated[
        int | None,
        Form(ge=16, le=1_000_000, description="Visual words of the vocabulary (default 10000)."),
    ] = None,
    max_features: Annotated[
        int | None,
        Form(ge=64, le=65_536, description="SIFT features per photo at most (default 4096)."),
    ] = None,
    max_size: Annotated[
        int | None,
        Form(ge=64, le=16_384, description="Long side photos are resized to (default 1024)."),
    ] = None,
) -> DatasetOut:
    """Check the archive completely (size while streaming, zip slip, links, member count and
    uncompressed size, every photo decoded with the pixel limit), store it and queue its index
    job (features, vocabulary, tf-idf, similarity graph). A rejected upload leaves nothing
    behind. Poll `GET /datasets/{id}` until `status` is `succeeded`."""
    index_config = {
        key: value
        for key, value in (
            ("vocab_size", vocab_size),
            ("max_features", max_features),
            ("max_size", max_size),
        )
        if value is not None
    }
    dataset, job = service.create_dataset(
        session=session,
        settings=settings,
        store=store,
        name=name,
        archive=archive.file,
        index_config=index_config,
        owner=caller,
    )
    set_location(request, response, "get_dataset", dataset_id=dataset.id)
    return dataset_out(dataset, job)


@router.get(
    "",
    response_model=DatasetPage,
    summary="List datasets",
    responses={
        **success_response(
            DatasetPage,
            description="A page of datasets, newest first",
            example={
                "items": [DatasetOut.model_config["json_schema_extra"]["examples"][0]],
                "total": 1,
                "limit": 50,
                "offset": 0,
            },
        ),
        **error_responses(422, examples={422: PAGE_LIMIT_EXAMPLE}),
    },
)
def list_datasets(
    session: ReadSessionDep,
    _caller: ReadCaller,
    status: StatusQuery = None,
    limit: LimitQuery = 50,
    offset: OffsetQuery = 0,
) -> DatasetPage:
    """Datasets, newest first, with the status of their index job. Offset pagination: `total`
    counts every matching dataset; the next page starts at `offset + limit` while that is below
    `total`."""
    page, total = service.list_datasets(
        session=session, status=statuses(status), offset=offset, limit=limit
    )
    jobs = service.index_jobs(session=session, datasets=page)
    return DatasetPage(
        items=[dataset_out(d, jobs.get(d.index_job_id or "")) for d in page],
        total=total,
        limit=limit,
        offset=offset,
    )


@router.get(
    "/{dataset_id}",
    response_model=DatasetOut,
    summary="Get a dataset",
    responses={
        **success_response(DatasetOut),
        **error_responses(404, 422, examples={404: _NOT_FOUND, 422: _ID_TOO_LONG}),
    },
)
def get_dataset(
    session: ReadSessionDep, _caller: ReadCaller, dataset_id: DatasetIdPath
) -> DatasetOut:
    """Status (that of its index job), images, places, points and errors of a dataset."""
    dataset = service.get_dataset(session=session, dataset_id=dataset_id, field="dataset_id")
    jobs = service.index_jobs(session=session, datasets=[dataset])
    return dataset_out(dataset, jobs.get(dataset.index_job_id or ""))


@router.delete(
    "/{dataset_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    response_class=Response,
    summary="Delete a dataset",
    responses={
        204: {"description": "Deleted: the row, then its files (the upload and its index)"},
        **error_responses(
            404,
            409,
            422,
            examples={
                404: _NOT_FOUND,
                409: (
                    "in_use",
                    "dataset '0b6a3f52-...' is read by reduction job '5f0c2d1e-...', which is "
                    "running; cancel it or wait until it finishes",
                    "dataset_id",
                ),
                422: _ID_TOO_LONG,
            },
        ),
    },
)
def delete_dataset(
    session: SessionDep, store: StoreDep, caller: WriteCaller, dataset_id: DatasetIdPath
) -> Response:
    """The owner or an admin deletes a dataset. 409 (naming the job) while a queued or running
    job reads it (its index job, a reduction). Versions reduced from it stay."""
    deletion.delete_dataset(session=session, store=store, dataset_id=dataset_id, caller=caller)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
