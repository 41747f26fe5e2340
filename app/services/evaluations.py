"""Evaluation jobs: localize uploaded query photos against published database versions.

The request checks everything a user can get wrong before a job exists: the versions must be
published, the archive must be safe (the dataset upload checks of :mod:`app.services.uploads`),
hold photos in one folder per place (the folder name is the expected place) and, when it holds a
COLMAP/Bundler/NVM model, that model is the ground truth and must name the query photos. The
archive is then stored under ``evaluations/<job id>/`` and an ``evaluation`` job queued.

The job (:func:`run_evaluation`, in a worker's child process) opens each version read-only,
extracts every query's features once per index configuration and runs
:func:`app.core.evaluation.evaluate_queries`; its result is one measure set per version plus the
version's size. Versions are immutable: the job never writes into them.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

from sqlalchemy.orm import Session

from app.config import Settings
from app.core.errors import InputError
from app.jobs import JobCancelled, get_job, list_jobs
from app.models import Job
from app.services.databases import get_version
from app.services.errors import NotFoundError
from app.services.jobs import cancel_unfinished, create_owned_job
from app.services.keys import ANONYMOUS_ADMIN, Caller
from app.services.ownership import require_owner
from app.services.uploads import check_images, detect_layout, extract_archive, extraction_limits
from app.store import ArtifactStore
from schemas import SQL_INTEGER_MAX

JOB_KIND = "evaluation"
_VERSION_NUMBER = re.compile(r"[0-9]{1,10}")
QUERIES_FOLDER = "queries"
MAX_VERSIONS = 16


def parse_version_refs(values: Sequence[str]) -> list[tuple[str, int | None]]:
    """``["landmarks:2", "landmarks"]`` -> ``[("landmarks", 2), ("landmarks", None)]``
    (None: the latest version)."""
    refs: list[tuple[str, int | None]] = []
    for raw in values:
        for item in (part.strip() for part in raw.split(",")):
            if not item:
                continue
            name, _, number = item.partition(":")
            if not name:
                raise InputError(f"{item!r}: expected NAME or NAME:VERSION", field="versions")
            if number:
                # ASCII digits only: str.isdigit() also accepts '²' and other Unicode digits.
                if not _VERSION_NUMBER.fullmatch(number) or not 1 <= int(number) <= SQL_INTEGER_MAX:
                    raise InputError(
                        f"{item!r}: the version must be an integer from 1 to {SQL_INTEGER_MAX} "
                        "(ASCII digits)",
                        field="versions",
                    )
                refs.append((name, int(number)))
            else:
                refs.append((name, None))
    if not refs:
        raise InputError(
            "give at least one database version (NAME:VERSION, or NAME for its latest)",
            field="versions",
        )
    if len(refs) > MAX_VERSIONS:
        raise InputError(f"at most {MAX_VERSIONS} versions per evaluation", field="versions")
    return refs


def _check_ground_truth(model_path: Path, query_names: list[str]) -> dict[str, Any]:
    """Read the uploaded model; InputError unless it names at least one query photo."""
    from app.core.evaluation import match_image_name, name_index
    from app.core.sfm_io import read_model

    try:
        model = read_model(model_path)
    except InputError as error:
        raise InputError(
            f"ground-truth model: {error.message}", field="archive", code=error.code
        ) from error
    index = name_index([image.name for image in model.images.values()])
    covered = [name for name in query_names if match_image_name(name, index) is not None]
    if not covered:
        sample = ", ".join(sorted(index)[:3]) or "none"
        raise InputError(
            f"the ground-truth model's image names ({sample}, ...) match none of the "
            f"{len(query_names)} query photos (e.g. {query_names[0]!r}); name its images like "
            "the photos",
            field="archive",
            code="ground_truth_mismatch",
        )
    return {"images": len(model.images), "queries_covered": len(covered)}


def create_evaluation(
    *,
    session: Session,
    settings: Settings,
    store: ArtifactStore,
    archive: IO[bytes],
    versions: Sequence[str],
    min_registered_inliers: int = 12,
    owner: Caller = ANONYMOUS_ADMIN,
) -> Job:
    """Check the request and the archive, store the queries, queue the job (committed); the
    job belongs to ``owner`` (held to its QUOTA_JOBS)."""
    from app.core.features import IMAGE_SUFFIXES

    refs = parse_version_refs(versions)
    if min_registered_inliers < 1:
        raise InputError("must be at least 1", field="min_registered_inliers")
    targets = []
    for name, number in refs:
        row = get_version(
            session=session,
            name=name,
            version=number,
            name_field="versions",
            version_field="versions",
        )
        if not Path(row.path).is_dir():
            raise NotFoundError(
                f"the files of {name!r} version {row.version} are missing from the artifact store",
                field="versions",
            )
        targets.append({"database": row.name, "version": row.version, "path": row.path})

    limits = extraction_limits(settings, archive)
    staging = store.staging_dir()
    final: Path | None = None
    try:
        extract_archive(archive, staging / QUERIES_FOLDER, limits=limits)
        layout = detect_layout(staging / QUERIES_FOLDER, image_suffixes=IMAGE_SUFFIXES)
        check_images(layout, max_pixels=settings.max_image_pixels)
        queries = [
            {"path": str(image.relative_to(staging)), "location": place.name}
            for place in layout.places
            for image in place.images
        ]
        ground_truth = None
        truth_info = None
        if layout.model_path is not None:
            truth_info = _check_ground_truth(
                layout.model_path, [Path(q["path"]).name for q in queries]
            )
            ground_truth = str(layout.model_path.relative_to(staging))

        job = create_owned_job(
            session=session,
            kind=JOB_KIND,
            params={
                "versions": targets,
                "queries": queries,
                "places": [place.name for place in layout.places],
                "ground_truth": ground_truth,
                "ground_truth_info": truth_info,
                "min_registered_inliers": int(min_registered_inliers),
            },
            settings=settings,
            owner_key_id=owner.key_id,
        )
        # The folder is named after the job (its id exists once the row is flushed).
        final = store.root / "evaluations" / job.id
        job.params = {**job.params, "queries_dir": str(final)}
        session.flush()
        final.parent.mkdir(parents=True, exist_ok=True)
        os.rename(staging, final)
        session.commit()
        return job
    except BaseException:
        session.rollback()
        if final is not None and final.exists():
            store.discard(final)
        raise
    finally:
        if staging.exists():
            store.discard(staging)


def get_evaluation(*, session: Session, job_id: str) -> Job:
    job = get_job(session=session, job_id=job_id, kind=JOB_KIND)
    if job is None:
        raise NotFoundError(f"no evaluation job with id {job_id!r}", field="job_id")
    return job


def list_evaluations(
    *, session: Session, status: Sequence[str] | None, offset: int, limit: int
) -> tuple[list[Job], int]:
    return list_jobs(
        session=session,
        kind=JOB_KIND,
        status=list(status) if status else None,
        offset=offset,
        limit=limit,
    )


def cancel_evaluation(*, session: Session, job_id: str, caller: Caller = ANONYMOUS_ADMIN) -> Job:
    job = get_evaluation(session=session, job_id=job_id)
    require_owner(
        caller, job.owner_key_id, what=f"evaluation {job.id!r}", action="cancel it", field="job_id"
    )
    return cancel_unfinished(session=session, job=job, label="evaluation")


# ------------------------------------------------------------------------------ the job


def run_evaluation(ctx: Any) -> dict[str, Any]:
    """Job handler (``workers.tasks.JobContext`` -> result dict): every version, one query set.

    The workers register it as the ``evaluation`` kind (workers.tasks)."""
    from app.core.database import LocalizationDatabase
    from app.core.evaluation import evaluate_queries, extract_query_features
    from app.core.localize import Localizer

    params = ctx.params
    root = Path(params["queries_dir"])
    queries = [root / q["path"] for q in params["queries"]]
    expected = [q["location"] for q in params["queries"]]
    ground_truth = None
    if params.get("ground_truth"):
        from app.core.sfm_io import read_model

        ground_truth = read_model(root / params["ground_truth"])

    features_by_config: dict[str, list] = {}
    evaluations = []
    versions = params["versions"]
    for position, target in enumerate(versions):
        if ctx.should_stop():
            raise JobCancelled("cancelled")
        label = f"{target['database']} v{target['version']}"
        ctx.progress(position / len(versions), f"{label}: opening")
        database = LocalizationDatabase.open(Path(target["path"]))
        localizer = Localizer(database)
        config_key = repr(database.config)
        if config_key not in features_by_config:
            ctx.progress(position / len(versions), f"{label}: query features")
            features_by_config[config_key] = extract_query_features(localizer, queries)

        def progress(
            fraction: float, stage: str, position: int = position, label: str = label
        ) -> None:
            ctx.progress((position + fraction) / len(versions), f"{label}: {stage}")

        try:
            result = evaluate_queries(
                localizer,
                queries,
                expected_locations=expected,
                ground_truth=ground_truth,
                min_registered_inliers=int(params.get("min_registered_inliers", 12)),
                query_features=features_by_config[config_key],
                should_stop=ctx.should_stop,
                progress=progress,
            )
        except InterruptedError as error:
            raise JobCancelled("cancelled") from error
        stats = database.stats()
        evaluations.append(
            {
                "database": target["database"],
                "version": target["version"],
                "size": {
                    "images": stats["images"],
                    "points": stats["points"],
                    "bytes": stats["bytes"],
                },
                **result,
            }
        )
    ctx.progress(1.0, "done")
    return {"evaluations": evaluations}
