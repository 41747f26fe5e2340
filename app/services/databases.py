"""Published database versions: listing, manifests and downloads (read-only)."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import BinaryIO

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.core.errors import InputError
from app.models import Database, Version
from app.services.errors import NotFoundError
from app.store import ArtifactStore


@dataclass(frozen=True)
class DatabaseSummary:
    name: str
    versions: int
    latest_version: int | None
    created_at: datetime
    updated_at: datetime | None


def list_databases(*, session: Session) -> list[DatabaseSummary]:
    """Every named database with its number of versions, newest first (by creation; the name
    breaks ties)."""
    rows = session.execute(
        select(
            Database.name,
            Database.created_at,
            func.count(Version.id),
            func.max(Version.version),
            func.max(Version.created_at),
        )
        .outerjoin(Version, Version.name == Database.name)
        .group_by(Database.name, Database.created_at)
        .order_by(Database.created_at.desc(), Database.name)
    ).all()
    return [
        DatabaseSummary(name, int(count), latest, created, updated)
        for name, created, count, latest, updated in rows
    ]


def require_database(session: Session, name: str, *, field: str = "name") -> Database:
    """The database ``name``; 404 naming ``field``, the request's name for it (the path's
    ``name``, the localize form's ``database``)."""
    database = session.get(Database, name)
    if database is None:
        raise NotFoundError(f"no database named {name!r}", field=field)
    return database


def list_versions(*, session: Session, name: str) -> list[Version]:
    require_database(session, name)
    return list(
        session.scalars(
            select(Version).where(Version.name == name).order_by(Version.version.desc())
        )
    )


def get_version(
    *,
    session: Session,
    name: str,
    version: int | None = None,
    name_field: str = "name",
    version_field: str = "version",
) -> Version:
    """Version ``version`` of ``name``, or its latest when None. A 404 names the request's
    field for each (``name_field``, ``version_field``)."""
    require_database(session, name, field=name_field)
    query = select(Version).where(Version.name == name)
    if version is None:
        row = session.scalar(query.order_by(Version.version.desc()).limit(1))
        if row is None:
            raise NotFoundError(
                f"database {name!r} has no published version yet", field=version_field
            )
        return row
    row = session.scalar(query.where(Version.version == version))
    if row is None:
        raise NotFoundError(f"database {name!r} has no version {version}", field=version_field)
    return row


def version_archive(
    *, session: Session, store: ArtifactStore, name: str, version: int, cache_bytes: int
) -> BinaryIO:
    """The ``.tar.gz`` of a published version, open for reading (built on first request, kept
    in the archive cache of ``cache_bytes``, ARCHIVE_CACHE_BYTES)."""
    row = get_version(session=session, name=name, version=version)
    # The archive may take long to build: end the read transaction first (SQLite write lock).
    session.commit()
    try:
        return store.open_archive(row.name, row.version, cache_bytes=cache_bytes)
    except FileNotFoundError as error:
        raise NotFoundError(
            f"the files of {name!r} version {version} are missing from the artifact store",
            field="version",
        ) from error


def version_preview(*, session: Session, store: ArtifactStore, name: str, version: int) -> Path:
    """PNG preview of a published version (rendered on first request, then cached).

    For a reduction the picture shows the source dataset's full similarity graph with this
    version's keyframes marked and the full point cloud with its kept points.
    """
    import os
    import uuid

    from app.core.plots import render_database_preview
    from app.models import Dataset

    row = get_version(session=session, name=name, version=version)
    target = store.preview_path(row.name, row.version)
    if target.is_file():
        return target
    dataset = session.get(Dataset, row.dataset_id) if row.dataset_id else None
    parent = Path(dataset.database_path) if dataset and dataset.database_path else None
    if parent is not None and not parent.is_dir():
        parent = None
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = target.with_name(f".{target.stem}.{uuid.uuid4().hex}.png")
    try:
        render_database_preview(Path(row.path), temporary, parent_dir=parent)
        os.replace(temporary, target)
    finally:
        temporary.unlink(missing_ok=True)
    return target


def version_photo(*, session: Session, name: str, version: int, image: str, max_size: int) -> bytes:
    """JPEG of database image ``image`` of a published version, its long side at most
    ``max_size`` pixels, upright as its EXIF orientation says (as the features were extracted).

    The photo comes from the version's source dataset (a database stores features, not
    photos). NotFoundError (field ``image``) for a name the version does not hold, or when the
    dataset's photos are gone.
    """
    import io

    from PIL import Image, ImageOps

    from app.core.database import photo_paths, stored_image_names
    from app.models import Dataset, Job

    row = get_version(session=session, name=name, version=version)
    if image not in stored_image_names(Path(row.path)):
        raise NotFoundError(f"{name!r} version {version} has no image {image!r}", field="image")
    dataset = session.get(Dataset, row.dataset_id) if row.dataset_id else None
    job = session.get(Job, dataset.index_job_id) if dataset and dataset.index_job_id else None
    if dataset is None or job is None:
        raise NotFoundError(
            f"the photos of {name!r} version {version} are not stored (no source dataset)",
            field="image",
        )
    root = Path(dataset.storage_path)
    try:
        paths = photo_paths(
            [root / folder for folder in job.params.get("image_dirs", [])],
            job.params.get("locations") or None,
        )
    except InputError as error:
        raise NotFoundError(
            f"the photos of dataset {dataset.id} are missing from the artifact store",
            field="image",
        ) from error
    if image not in paths:
        raise NotFoundError(f"the photo of {image!r} is no longer stored", field="image")
    with Image.open(paths[image]) as photo:
        upright = ImageOps.exif_transpose(photo)
        upright.thumbnail((max_size, max_size))
        out = io.BytesIO()
        upright.convert("RGB").save(out, format="JPEG", quality=85)
    return out.getvalue()
