"""Datasets: an uploaded archive becomes a folder of places (and a model) plus an index job.

The upload is checked completely (see :mod:`app.services.uploads`) in a staging folder inside
the artifact store before anything else exists. Only then are the dataset row and its index
job added, the folder renamed into ``datasets/<id>/`` (atomic: same file system) and the
transaction committed; the job is enqueued after the commit. Any failure on the way removes the
folder and rolls the rows back, so a rejected upload leaves nothing behind.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.config import Settings
from app.core.errors import InputError
from app.models import JOB_STATUSES, Dataset, Job, new_id, utcnow
from app.services.errors import NotFoundError
from app.services.jobs import create_owned_job
from app.services.keys import ANONYMOUS_ADMIN, Caller
from app.services.quotas import check_upload_bytes
from app.services.uploads import (
    DatasetLayout,
    check_images,
    check_model,
    detect_layout,
    extract_archive,
    extraction_limits,
)
from app.store import ArtifactStore

UPLOAD_FOLDER = "upload"


def index_job_params(
    layout: DatasetLayout, staging: Path, config: dict[str, int] | None = None
) -> dict[str, Any]:
    """Parameters of the index job. Paths are relative to the dataset's folder (its
    ``storage_path``), so workers that mount the storage elsewhere find them too."""
    params: dict[str, Any] = {
        "image_dirs": [place.folder.relative_to(staging).as_posix() for place in layout.places],
        "model_path": (
            layout.model_path.relative_to(staging).as_posix() if layout.model_path else None
        ),
        "locations": [place.name for place in layout.places],
    }
    if config:
        params["config"] = dict(config)
    return params


def create_dataset(
    *,
    session: Session,
    settings: Settings,
    store: ArtifactStore,
    name: str,
    archive: IO[bytes],
    index_config: dict[str, int] | None = None,
    owner: Caller = ANONYMOUS_ADMIN,
) -> tuple[Dataset, Job]:
    """Check and store an uploaded archive; add the dataset and its queued index job (committed).

    ``index_config`` overrides fields of the core's ``IndexConfig`` (vocab_size, max_features,
    max_size). ``owner`` (the request's caller) owns both and is held to its QUOTA_BYTES and
    QUOTA_JOBS. Raises InputError (field ``archive`` or ``name``) for anything unacceptable,
    having removed every file it wrote.
    """
    from app.core.features import IMAGE_SUFFIXES

    name = name.strip()
    if not name:
        raise InputError("the dataset needs a non-empty name", field="name")
    limits = extraction_limits(settings, archive)
    staging = store.staging_dir()
    final: Path | None = None
    try:
        report = extract_archive(archive, staging / UPLOAD_FOLDER, limits=limits)
        layout = detect_layout(staging / UPLOAD_FOLDER, image_suffixes=IMAGE_SUFFIXES)
        check_images(layout, max_pixels=settings.max_image_pixels)
        check_model(layout)
        check_upload_bytes(
            session=session,
            settings=settings,
            owner=owner,
            adding=report.bytes_written,
            field="archive",
        )

        dataset_id = new_id()
        final = store.dataset_dir(dataset_id)
        dataset = Dataset(
            id=dataset_id,
            name=name,
            status="queued",
            storage_path=str(final),
            images=layout.image_count,
            places=[{"name": p.name, "images": len(p.images)} for p in layout.places],
            points=0,
            errors=[],
            info={
                "archive_format": report.format,
                "archive_members": report.members,
                "archive_bytes": report.bytes_written,
                "model_format": layout.model_format,
                "place_images": {p.name: len(p.images) for p in layout.places},
                "model_path": (
                    str(layout.model_path.relative_to(staging)) if layout.model_path else None
                ),
            },
            owner_key_id=owner.key_id,
            created_at=utcnow(),
        )
        session.add(dataset)
        session.flush()
        job = create_owned_job(
            session=session,
            kind="index",
            params=index_job_params(layout, staging, index_config),
            dataset_id=dataset.id,
            settings=settings,
            owner_key_id=owner.key_id,
        )
        dataset.index_job_id = job.id
        session.flush()
        final.parent.mkdir(parents=True, exist_ok=True)
        os.rename(staging, final)
        session.commit()
        return dataset, job
    except BaseException:
        session.rollback()
        if final is not None and final.exists():
            store.discard(final)
        raise
    finally:
        if staging.exists():
            store.discard(staging)


def get_dataset(*, session: Session, dataset_id: str, field: str | None = None) -> Dataset:
    dataset = session.get(Dataset, dataset_id)
    if dataset is None:
        raise NotFoundError(f"no dataset with id {dataset_id!r}", field=field)
    return dataset


def list_datasets(
    *,
    session: Session,
    status: Sequence[str] | None = None,
    offset: int = 0,
    limit: int = 50,
) -> tuple[list[Dataset], int]:
    """Datasets newest first, optionally filtered by status; returns ``(page, total)``."""
    conditions = []
    if status:
        unknown = sorted(set(status) - set(JOB_STATUSES))
        if unknown:
            raise InputError(
                f"unknown status {unknown}; accepted: {', '.join(JOB_STATUSES)}", field="status"
            )
        conditions.append(Dataset.status.in_(list(status)))
    total = session.scalar(select(func.count()).select_from(Dataset).where(*conditions)) or 0
    page = session.scalars(
        select(Dataset)
        .where(*conditions)
        .order_by(Dataset.created_at.desc(), Dataset.id)
        .offset(offset)
        .limit(limit)
    ).all()
    return list(page), int(total)


def index_jobs(*, session: Session, datasets: Sequence[Dataset]) -> dict[str, Job]:
    """The index job of each dataset, by job id (one query)."""
    ids = [d.index_job_id for d in datasets if d.index_job_id]
    if not ids:
        return {}
    return {job.id: job for job in session.scalars(select(Job).where(Job.id.in_(ids)))}
