"""Deleting datasets, versions and databases; pruning old versions; sweeping orphaned files.

Every deletion removes the rows first (one committed transaction) and the files after. Readers
go through the rows, so from the commit on nothing refers to the files; a process that dies
between the two steps leaves files without rows, never a row without its files, and
:func:`sweep` removes such files later (``slimloc serve`` runs it at start-up; ``slimloc
sweep`` on demand).

Something a queued or running job still reads is not deleted (409 naming the job): a dataset
is read by its index job and its reductions, a version by the evaluations that measure it.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable
from pathlib import Path

from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from app.models import Database, Dataset, Job, Version
from app.services.databases import get_version, require_database
from app.services.datasets import get_dataset
from app.services.errors import ConflictError
from app.services.keys import Caller
from app.services.ownership import require_owner
from app.store import ArtifactStore, owner_of_staging

logger = logging.getLogger(__name__)
_ACTIVE = ("queued", "running")


def _refuse_if_read(jobs: Iterable[Job], what: str, field: str) -> None:
    for job in jobs:
        raise ConflictError(
            f"{what} is read by {job.kind} job {job.id!r}, which is {job.status}; cancel it or "
            "wait until it finishes",
            field=field,
            code="in_use",
        )


def _evaluations_reading(session: Session, name: str, version: int | None) -> list[Job]:
    """Queued or running evaluations that read ``name`` (version ``version``, or any)."""
    jobs = session.scalars(
        select(Job).where(Job.kind == "evaluation", Job.status.in_(_ACTIVE)).order_by(Job.id)
    )
    return [
        job
        for job in jobs
        if any(
            target.get("database") == name and version in (None, target.get("version"))
            for target in (job.params or {}).get("versions", [])
        )
    ]


def delete_dataset(
    *, session: Session, store: ArtifactStore, dataset_id: str, caller: Caller
) -> None:
    """Delete a dataset: its row (its jobs stay, with ``dataset_id`` cleared), then its folder.
    Versions reduced from it stay: they are complete databases of their own."""
    dataset = get_dataset(session=session, dataset_id=dataset_id, field="dataset_id")
    require_owner(
        caller,
        dataset.owner_key_id,
        what=f"dataset {dataset.id!r}",
        action="delete it",
        field="dataset_id",
    )
    readers = session.scalars(
        select(Job).where(Job.dataset_id == dataset.id, Job.status.in_(_ACTIVE)).order_by(Job.id)
    )
    _refuse_if_read(readers, f"dataset {dataset.id!r}", "dataset_id")
    session.delete(dataset)  # jobs.dataset_id: ON DELETE SET NULL
    session.commit()
    store.remove_dataset(dataset_id)


def delete_version(
    *, session: Session, store: ArtifactStore, name: str, version: int, caller: Caller
) -> None:
    """Delete one version: its row, then its directory and cached archive and preview."""
    database = require_database(session, name)
    row = get_version(session=session, name=name, version=version)
    require_owner(
        caller,
        database.owner_key_id,
        what=f"database {name!r}",
        action="delete its versions",
        field="name",
    )
    _refuse_if_read(
        _evaluations_reading(session, name, version), f"{name!r} version {version}", "version"
    )
    session.delete(row)
    session.commit()
    store.remove_version(name, version)


def delete_database(*, session: Session, store: ArtifactStore, name: str, caller: Caller) -> None:
    """Delete a database and every version of it: the rows, then all its files. The name is
    free afterwards (the next key to publish into it owns it)."""
    database = require_database(session, name)
    require_owner(
        caller,
        database.owner_key_id,
        what=f"database {name!r}",
        action="delete it",
        field="name",
    )
    _refuse_if_read(_evaluations_reading(session, name, None), f"database {name!r}", "name")
    session.execute(delete(Version).where(Version.name == name))
    session.delete(database)
    session.commit()
    store.remove_database(name)


def prune_versions(*, session: Session, store: ArtifactStore, name: str, keep: int) -> list[int]:
    """Delete all but the newest ``keep`` versions of ``name`` (KEEP_VERSIONS; 0 keeps all),
    rows first, files after. A version a queued or running evaluation reads is kept this time
    (a later publish prunes it). Returns the deleted version numbers."""
    if keep <= 0:
        return []
    rows = list(
        session.scalars(select(Version).where(Version.name == name).order_by(Version.version))
    )
    surplus = rows[: max(0, len(rows) - keep)]
    if not surplus:
        return []
    in_use = {
        int(target["version"])
        for job in _evaluations_reading(session, name, None)
        for target in job.params.get("versions", [])
        if target.get("database") == name
    }
    pruned = [row for row in surplus if row.version not in in_use]
    for row in pruned:
        session.delete(row)
    session.commit()
    for row in pruned:
        store.remove_version(name, row.version)
    return [row.version for row in pruned]


# --------------------------------------------------------------------------- the sweep


def _old_enough(path: Path, grace_s: float, now: float) -> bool:
    try:
        return now - path.lstat().st_mtime >= grace_s
    except FileNotFoundError:
        return False


def sweep(*, session: Session, store: ArtifactStore, grace_s: float) -> list[str]:
    """Remove files that no row refers to and that are older than ``grace_s`` seconds (younger
    ones may belong to an upload or publish that is about to commit): dataset folders without a
    dataset, version directories, archives and previews without a version, database folders
    without a database, and abandoned staging folders. Returns the removed paths, relative to
    the storage root."""
    root = store.root
    now = time.time()
    datasets = set(session.scalars(select(Dataset.id)))
    versions = {
        (name, str(number))
        for name, number in session.execute(select(Version.name, Version.version))
    }
    databases = set(session.scalars(select(Database.name)))
    session.commit()  # end the read transaction before touching files

    removed: list[Path] = []

    def remove(path: Path) -> None:
        if not _old_enough(path, grace_s, now):
            return
        store.remove_orphan(path)
        removed.append(path)

    for path in _children(root / "datasets"):
        if path.name not in datasets:
            remove(path)
    # A folder of a database without a row holds no version with a row (versions.name is a
    # foreign key): it goes as a whole.
    for folder in _children(root / "databases"):
        if folder.name not in databases:
            remove(folder)
            continue
        for path in _children(folder):
            if (folder.name, path.name) not in versions:
                remove(path)
    for cache, suffix in (("archives", ".tar.gz"), ("previews", ".png")):
        for folder in _children(root / cache):
            if folder.name not in databases:
                remove(folder)
                continue
            for path in _children(folder):
                number = path.name.removesuffix(suffix)
                if number == path.name or (folder.name, number) not in versions:
                    remove(path)  # also the temporary file of a build that died
    for path in _children(store.staging_root):
        # A folder named after its process is recovery's (app.jobs.reconcile): it goes once that
        # process is dead, whatever its age (a long job's staging is old and still in use).
        if owner_of_staging(path) is None:
            remove(path)
    if removed:
        logger.warning("sweep removed %d orphaned file(s)/folder(s)", len(removed))
    return sorted(path.relative_to(root).as_posix() for path in removed)


def _children(folder: Path) -> list[Path]:
    try:
        return sorted(folder.iterdir())
    except FileNotFoundError:
        return []
