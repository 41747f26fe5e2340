"""/databases: published, immutable versions of reduced databases."""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Annotated, BinaryIO

from fastapi import APIRouter, Path, Query, Response, status
from fastapi.responses import FileResponse, StreamingResponse

from app.api.auth import ReadCaller, WriteCaller
from app.api.deps import LocalizersDep, ReadSessionDep, SessionDep, SettingsDep, StoreDep
from app.api.errors import error_responses, success_response
from app.models import Version
from app.services import databases as service
from app.services import deletion
from app.services.localization import version_top_view
from schemas import (
    DATABASE_NAME_PATTERN,
    SQL_INTEGER_MAX,
    DatabaseList,
    DatabaseOut,
    TopViewOut,
    VersionList,
    VersionOut,
)

router = APIRouter(prefix="/databases", tags=["databases"])

NamePath = Annotated[
    str,
    Path(
        pattern=DATABASE_NAME_PATTERN,
        description="The database's name (lower-case letters, digits, `.`, `_`, `-`).",
    ),
]
VersionPath = Annotated[
    int, Path(ge=1, le=SQL_INTEGER_MAX, description="The version number (1, 2, ...).")
]

_NAME_NOT_FOUND = ("not_found", "no database named 'landmarks'", "name")
_VERSION_NOT_FOUND = ("not_found", "database 'landmarks' has no version 3", "version")
_BAD_NAME = (
    "invalid_input",
    "name: String should match pattern '^[a-z0-9][a-z0-9_.-]{0,63}$'",
    "name",
)
_BAD_VERSION = (
    "invalid_input",
    "version: Input should be greater than or equal to 1",
    "version",
)
_IN_USE = (
    "in_use",
    "'landmarks' version 2 is read by evaluation job '7d1f0a3b-...', which is running; cancel "
    "it or wait until it finishes",
    "version",
)


def _version_errors(*statuses: int) -> dict[int | str, dict]:
    """The 404 and 422 of an operation on one version (name and version in the path)."""
    return error_responses(
        *statuses, examples={404: _VERSION_NOT_FOUND, 409: _IN_USE, 422: _BAD_VERSION}
    )


def _attachment(filename: str) -> dict[str, dict]:
    return {
        "Content-Disposition": {
            "description": f'`attachment; filename="{filename}"`: the name to save it under.',
            "schema": {"type": "string"},
        }
    }


def version_out(row: Version) -> VersionOut:
    return VersionOut.model_validate(
        {
            "name": row.name,
            "version": row.version,
            "dataset_id": row.dataset_id,
            "job_id": row.job_id,
            "kind": row.kind,
            "method": row.method,
            "params": row.params or {},
            "statistics": row.statistics or {},
            "created_at": row.created_at,
            "checksum": row.checksum,
            "size_bytes": row.size_bytes,
        }
    )


@router.get(
    "",
    response_model=DatabaseList,
    summary="List databases",
    responses={**success_response(DatabaseList, description="Every database, by name")},
)
def list_databases(session: ReadSessionDep, _caller: ReadCaller) -> DatabaseList:
    """Every database by name, with its number of versions and its latest one (a catalogue of
    names, not paged)."""
    return DatabaseList(
        items=[
            DatabaseOut(
                name=s.name,
                versions=s.versions,
                latest_version=s.latest_version,
                created_at=s.created_at,
                updated_at=s.updated_at,
            )
            for s in service.list_databases(session=session)
        ]
    )


@router.get(
    "/{name}/versions",
    response_model=VersionList,
    summary="List the versions of a database",
    responses={
        **success_response(VersionList, description="Every version, newest first"),
        **error_responses(404, 422, examples={404: _NAME_NOT_FOUND, 422: _BAD_NAME}),
    },
)
def list_versions(session: ReadSessionDep, _caller: ReadCaller, name: NamePath) -> VersionList:
    """Every published version's manifest, newest first (the highest version number): the first
    item is the latest, the version `POST /localize` uses when none is given. Not paged:
    `KEEP_VERSIONS` bounds how many a database keeps."""
    rows = service.list_versions(session=session, name=name)
    return VersionList(name=name, items=[version_out(row) for row in rows])


@router.get(
    "/{name}/versions/{version}",
    response_model=VersionOut,
    summary="Get a version's manifest",
    responses={**success_response(VersionOut), **_version_errors(404, 422)},
)
def get_version(
    session: ReadSessionDep, _caller: ReadCaller, name: NamePath, version: VersionPath
) -> VersionOut:
    """Source dataset, kind, method, params, statistics, created time, content checksum and size
    in bytes of one published version."""
    return version_out(service.get_version(session=session, name=name, version=version))


@router.get(
    "/{name}/versions/{version}/archive",
    response_class=FileResponse,
    summary="Download a version",
    responses={
        200: {
            "description": "The version's directory as a .tar.gz (top folder "
            "`<name>-v<version>`, with its version.json manifest)",
            "headers": _attachment("<name>-v<version>.tar.gz"),
            "content": {
                "application/gzip": {
                    "schema": {"type": "string", "format": "binary"},
                    "example": "(binary .tar.gz)",
                }
            },
        },
        **_version_errors(404, 422),
    },
)
def download_version(
    session: ReadSessionDep,
    settings: SettingsDep,
    store: StoreDep,
    _caller: ReadCaller,
    name: NamePath,
    version: VersionPath,
) -> StreamingResponse:
    """The version as a `.tar.gz` to download (built on the first request, then cached):
    the files `slimloc localize --database` reads, and its `version.json` manifest."""
    handle = service.version_archive(
        session=session,
        store=store,
        name=name,
        version=version,
        cache_bytes=settings.archive_cache_bytes,
    )
    return StreamingResponse(
        _chunks(handle),
        media_type="application/gzip",
        headers={
            "Content-Length": str(os.fstat(handle.fileno()).st_size),
            "Content-Disposition": f'attachment; filename="{name}-v{version}.tar.gz"',
        },
    )


def _chunks(handle: BinaryIO, size: int = 1 << 20) -> Iterator[bytes]:
    with handle:
        while block := handle.read(size):
            yield block


@router.get(
    "/{name}/versions/{version}/preview.png",
    response_class=FileResponse,
    summary="Preview a version",
    responses={
        200: {
            "description": "PNG: the similarity graph with the version's keyframes marked and a "
            "top view of the point cloud with its kept points",
            "headers": {
                "Content-Disposition": {
                    "description": '`inline; filename="<name>-v<version>.png"`: shown in '
                    "place, and the name to save it under.",
                    "schema": {"type": "string"},
                }
            },
            "content": {
                "image/png": {
                    "schema": {"type": "string", "format": "binary"},
                    "example": "(binary PNG)",
                }
            },
        },
        **_version_errors(404, 422),
    },
)
def preview_version(
    session: ReadSessionDep,
    store: StoreDep,
    _caller: ReadCaller,
    name: NamePath,
    version: VersionPath,
) -> FileResponse:
    """A picture of what the reduction kept (rendered on the first request, then cached)."""
    path = service.version_preview(session=session, store=store, name=name, version=version)
    return FileResponse(
        path,
        media_type="image/png",
        content_disposition_type="inline",
        filename=f"{name}-v{version}.png",
    )


@router.delete(
    "/{name}/versions/{version}",
    status_code=status.HTTP_204_NO_CONTENT,
    response_class=Response,
    summary="Delete a version",
    responses={
        204: {"description": "Deleted: the row, then its files, archive and preview"},
        **_version_errors(404, 409, 422),
    },
)
def delete_version(
    session: SessionDep, store: StoreDep, caller: WriteCaller, name: NamePath, version: VersionPath
) -> Response:
    """The database's owner or an admin deletes one version. 409 (naming the job) while a
    queued or running evaluation reads it. `POST /localize` without a version then answers
    from the newest version left."""
    deletion.delete_version(session=session, store=store, name=name, version=version, caller=caller)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.delete(
    "/{name}",
    status_code=status.HTTP_204_NO_CONTENT,
    response_class=Response,
    summary="Delete a database",
    responses={
        204: {"description": "Deleted: every version's row, then every file; the name is free"},
        **error_responses(
            404,
            409,
            422,
            examples={
                404: _NAME_NOT_FOUND,
                409: (
                    "in_use",
                    "database 'landmarks' is read by evaluation job '7d1f0a3b-...', which is "
                    "running; cancel it or wait until it finishes",
                    "name",
                ),
                422: _BAD_NAME,
            },
        ),
    },
)
def delete_database(
    session: SessionDep, store: StoreDep, caller: WriteCaller, name: NamePath
) -> Response:
    """The owner or an admin deletes a database with all its versions. 409 (naming the job)
    while a queued or running evaluation reads one of them."""
    deletion.delete_database(session=session, store=store, name=name, caller=caller)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get(
    "/{name}/versions/{version}/images/{image:path}",
    response_class=Response,
    summary="Get a database photo",
    responses={
        200: {
            "description": "JPEG of the photo, upright, its long side at most `max_size`",
            "content": {
                "image/jpeg": {
                    "schema": {"type": "string", "format": "binary"},
                    "example": "(binary JPEG)",
                }
            },
        },
        **error_responses(
            404,
            422,
            examples={
                404: (
                    "not_found",
                    "'landmarks' version 2 has no image 'lund_door/DSC_0099.JPG'",
                    "image",
                ),
                422: (
                    "invalid_input",
                    "max_size: Input should be less than or equal to 4096",
                    "max_size",
                ),
            },
        ),
    },
)
def get_version_photo(
    session: ReadSessionDep,
    _caller: ReadCaller,
    name: NamePath,
    version: VersionPath,
    image: Annotated[
        str,
        Path(
            description="An image name of the version, as `match.image` of `POST /localize` "
            "names it (`place/file.jpg` for several places)."
        ),
    ],
    max_size: Annotated[
        int, Query(ge=16, le=4096, description="Long side of the answer in pixels.")
    ] = 1024,
) -> Response:
    """The photo behind a database image, from the version's source dataset, e.g. to show the
    matched photo of a localization beside the query. Its pixels are those of
    `inlier_keypoints` scaled by `max_size` over the longer of `database_size`."""
    photo = service.version_photo(
        session=session, name=name, version=version, image=image, max_size=max_size
    )
    # Versions are immutable, and so is their photo.
    return Response(photo, media_type="image/jpeg", headers={"Cache-Control": "max-age=86400"})


@router.get(
    "/{name}/versions/{version}/top-view",
    response_model=TopViewOut,
    summary="Get a place's top view",
    responses={
        **success_response(TopViewOut),
        **error_responses(
            404,
            422,
            examples={
                404: _VERSION_NOT_FOUND,
                422: (
                    "invalid_input",
                    "place 'sacre_coeur' has no 3D points in this version (places: lund_door)",
                    "place",
                ),
            },
        ),
    },
)
def get_top_view(
    session: ReadSessionDep,
    localizers: LocalizersDep,
    _caller: ReadCaller,
    name: NamePath,
    version: VersionPath,
    place: Annotated[
        str | None,
        Query(
            max_length=255,
            description="The place (as `location` of `POST /localize` names it); the place "
            "with the most 3D points when omitted.",
        ),
    ] = None,
) -> TopViewOut:
    """The place's 3D points and database cameras on the ground plane, and the `basis` that
    puts any world point there, e.g. a localized photo's `pose.center`: what the web page draws
    under a localization. 422 naming `version` when the version has no 3D points."""
    return TopViewOut.model_validate(
        version_top_view(
            session=session, cache=localizers, database=name, version=version, place=place
        )
    )
