"""Artifacts on disk: uploaded datasets, and immutable published database versions.

Layout under the storage root (a local folder, or a mount shared by the API and all workers)::

    datasets/<dataset id>/          an extracted upload and the full database built from it
    databases/<name>/<version>/     a published version (read-only) with its version.json
    archives/<name>/<version>.tar.gz  download cache of a version (ARCHIVE_CACHE_BYTES, LRU)
    previews/<name>/<version>.png   preview cache of a version
    .staging/<pid>@<host>~<random>/  work in progress of one process; renamed into place when
                                    published, removed by recovery once that process is dead

A version is published by writing it completely under ``.staging`` (same file system, so the
final ``rename`` is atomic), fsyncing it, taking the next number by INSERTing a row under
UNIQUE(name, version) -- a concurrent publisher that took the same number makes the INSERT fail
and the loser retries with the next one -- and renaming it into place before the row commits.
Readers list versions from committed rows only, so they never see half a version; a directory
left by a publisher that died between rename and commit has no row, and the next publisher
that takes its number removes it.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import stat
import tarfile
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any, BinaryIO

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.models import Database, Version, utcnow

# Not "manifest.json": a localization database directory (app.core.database) has its own.
MANIFEST = "version.json"
_PUBLISH_ATTEMPTS = 50


def _fsync_tree(root: Path) -> None:
    """Flush every file and directory under ``root`` (and root's parent entry) to disk."""
    for directory, _dirs, files in os.walk(root):
        for name in files:
            fd = os.open(os.path.join(directory, name), os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        _fsync_dir(Path(directory))


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def content_checksum(root: Path, *, exclude: tuple[str, ...] = (MANIFEST,)) -> tuple[str, int]:
    """``("sha256:<hex>", size_bytes)`` of the files under ``root``.

    The checksum is SHA-256 over the lines ``"<sha256 of file>  <relative path>\\n"`` sorted by
    path (what ``sha256sum`` prints), so it depends on names and contents only, not on
    timestamps; top-level ``exclude`` files (the manifest, which holds the checksum) are left
    out of both numbers.
    """
    lines: list[str] = []
    size = 0
    files = {p.relative_to(root).as_posix(): p for p in root.rglob("*") if p.is_file()}
    for relative in sorted(files):  # by the path string, byte order
        path = files[relative]
        if relative in exclude:
            continue
        digest = hashlib.sha256()
        with open(path, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
        lines.append(f"{digest.hexdigest()}  {relative}\n")
        size += path.stat().st_size
    total = hashlib.sha256("".join(lines).encode()).hexdigest()
    return f"sha256:{total}", size


def _make_read_only(root: Path) -> None:
    for directory, dirs, files in os.walk(root):
        for name in files:
            os.chmod(os.path.join(directory, name), stat.S_IRUSR | stat.S_IRGRP | stat.S_IROTH)
        for name in dirs:
            os.chmod(os.path.join(directory, name), 0o555)
    os.chmod(root, 0o555)


def staging_owner(pid: int | None = None, host: str | None = None) -> str:
    """``pid@host``: the owner part of a staging directory's name."""
    return f"{os.getpid() if pid is None else pid}@{host or socket.gethostname()}"


def owner_of_staging(path: Path) -> str | None:
    """The ``pid@host`` a staging directory is named after, or None for another name."""
    owner = Path(path).name.split("~", 1)[0]
    pid, at, host = owner.partition("@")
    return owner if at and host and pid.isascii() and pid.isdigit() else None


def process_exists(pid: int) -> bool:
    """Whether a process ``pid`` exists on this host."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process: alive
    return True


def _remove_tree(path: Path) -> None:
    """Remove ``path`` even when it was made read-only."""
    if not path.exists():
        return
    for directory, dirs, _files in os.walk(path):
        os.chmod(directory, 0o755)
        for name in dirs:
            os.chmod(os.path.join(directory, name), 0o755)
    shutil.rmtree(path)


class ArtifactStore:
    """Files of the service under one root directory (see the module docstring)."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root).resolve()

    # ------------------------------------------------------------------ paths

    @property
    def staging_root(self) -> Path:
        return self.root / ".staging"

    def staging_dir(self) -> Path:
        """A new empty directory inside the root (same file system: rename is atomic), named
        after this process (:func:`staging_owner`) so that recovery can remove it if the
        process dies before it does."""
        self.staging_root.mkdir(parents=True, exist_ok=True)
        return Path(tempfile.mkdtemp(dir=self.staging_root, prefix=f"{staging_owner()}~"))

    def remove_staging_of(self, owner: str) -> int:
        """Remove the staging directories of ``owner`` (``pid@host``), a process known to be
        dead; returns how many."""
        removed = 0
        if not self.staging_root.is_dir():
            return 0
        for path in self.staging_root.iterdir():
            if path.is_dir() and path.name.split("~", 1)[0] == owner:
                _remove_tree(path)
                removed += 1
        return removed

    def remove_dead_staging(self) -> int:
        """Remove the staging directories of this host's processes that no longer exist (a
        worker or API process killed mid-job or mid-upload); returns how many."""
        host = socket.gethostname()
        removed = 0
        if not self.staging_root.is_dir():
            return 0
        for path in self.staging_root.iterdir():
            owner = owner_of_staging(path)
            if owner is None or not path.is_dir():
                continue
            pid, _, owner_host = owner.partition("@")
            if owner_host == host and not process_exists(int(pid)):
                _remove_tree(path)
                removed += 1
        return removed

    def dataset_dir(self, dataset_id: str) -> Path:
        return self.root / "datasets" / dataset_id

    def database_dir(self, name: str) -> Path:
        return self.root / "databases" / name

    def version_path(self, name: str, version: int) -> Path:
        return self.database_dir(name) / str(int(version))

    def archive_path(self, name: str, version: int) -> Path:
        return self.root / "archives" / name / f"{int(version)}.tar.gz"

    def preview_path(self, name: str, version: int) -> Path:
        return self.root / "previews" / name / f"{int(version)}.png"

    def version_caches(self, name: str, version: int) -> list[Path]:
        """Files rendered from a version on request (its archive and preview)."""
        return [self.archive_path(name, version), self.preview_path(name, version)]

    # ------------------------------------------------------------------ removing

    def remove_version(self, name: str, version: int) -> None:
        """Remove a version's files and caches (after its row is gone)."""
        _remove_tree(self.version_path(name, version))
        for cached in self.version_caches(name, version):
            cached.unlink(missing_ok=True)

    def remove_database(self, name: str) -> None:
        """Remove every file of database ``name`` (after its rows are gone)."""
        _remove_tree(self.database_dir(name))
        for cache in (self.root / "archives" / name, self.root / "previews" / name):
            _remove_tree(cache)

    def remove_dataset(self, dataset_id: str) -> None:
        """Remove a dataset's folder: the upload and the database built from it."""
        _remove_tree(self.dataset_dir(dataset_id))

    def remove_orphan(self, path: Path) -> None:
        """Remove a file or folder under the root that no row refers to (the sweep)."""
        path = Path(path)
        parent = path.parent.resolve()
        if parent != self.root and self.root not in parent.parents:
            raise ValueError(f"{path} is not inside {self.root}")
        if path.is_dir() and not path.is_symlink():
            _remove_tree(path)
        else:
            path.unlink(missing_ok=True)

    def discard(self, path: Path) -> None:
        """Remove a staging or dataset directory (never a published version)."""
        resolved = Path(path).resolve()
        if self.root / "databases" in resolved.parents:
            raise ValueError(f"refusing to remove published version {resolved}")
        _remove_tree(resolved)

    # ------------------------------------------------------------------ publishing

    def publish_version(
        self,
        *,
        session: Session,
        name: str,
        staging: Path,
        manifest: dict[str, Any],
        job_id: str | None = None,
        commit: bool = True,
        owner_key_id: str | None = None,
    ) -> Version:
        """Publish the complete directory ``staging`` as the next version of ``name``.

        ``manifest`` holds the descriptive fields (dataset_id, kind, method, params,
        statistics); name, version, checksum, size_bytes, created_at and job_id are added, and
        the whole manifest is written to ``<version>/version.json``. With ``commit=False`` the
        caller commits (and must, for the version to exist); the directory is already in place.
        A database created by this publish belongs to ``owner_key_id``.
        """
        staging = Path(staging).resolve()
        if self.root not in staging.parents:
            raise ValueError(f"staging directory {staging} is not inside {self.root}")
        if (staging / MANIFEST).exists():
            raise ValueError(f"{staging} already has a {MANIFEST}")
        checksum, size_bytes = content_checksum(staging)
        _fsync_tree(staging)
        self._ensure_database_row(session, name, owner_key_id)
        created_at = utcnow()
        for _ in range(_PUBLISH_ATTEMPTS):
            latest = session.scalar(select(func.max(Version.version)).where(Version.name == name))
            number = int(latest or 0) + 1
            target = self.version_path(name, number)
            row = Version(
                name=name,
                version=number,
                job_id=job_id,
                dataset_id=manifest.get("dataset_id"),
                kind=manifest.get("kind"),
                method=manifest.get("method"),
                params=manifest.get("params") or {},
                statistics=manifest.get("statistics") or {},
                checksum=checksum,
                size_bytes=size_bytes,
                path=str(target),
                created_at=created_at,
            )
            savepoint = session.begin_nested()
            try:
                session.add(row)
                session.flush()
            except IntegrityError:
                savepoint.rollback()
                if job_id is not None and self.version_for_job(session, job_id) is not None:
                    raise
                continue  # another publisher took this number first: take the next one
            savepoint.commit()
            full_manifest = {
                **manifest,
                "name": name,
                "version": number,
                "job_id": job_id,
                "checksum": checksum,
                "size_bytes": size_bytes,
                "created_at": created_at.isoformat(),
            }
            (staging / MANIFEST).write_text(json.dumps(full_manifest, indent=2, sort_keys=True))
            _fsync_tree(staging)
            target.parent.mkdir(parents=True, exist_ok=True)
            if target.exists():
                # Left by a publisher that died after its rename and before its commit, or by a
                # deletion that died after its commit: no row owns it (we hold the number), so
                # it is garbage.
                _remove_tree(target)
            # Cached renderings of an earlier version that had this number (deleted since).
            for cached in self.version_caches(name, number):
                cached.unlink(missing_ok=True)
            os.rename(staging, target)
            _fsync_dir(target.parent)
            _make_read_only(target)
            if commit:
                session.commit()
            return row
        raise RuntimeError(f"could not allocate a version of {name!r} in {_PUBLISH_ATTEMPTS} tries")

    @staticmethod
    def version_for_job(session: Session, job_id: str) -> Version | None:
        return session.scalar(select(Version).where(Version.job_id == job_id))

    @staticmethod
    def _ensure_database_row(session: Session, name: str, owner_key_id: str | None) -> None:
        if session.get(Database, name) is not None:
            return
        dialect = session.get_bind().dialect.name
        if dialect == "postgresql":
            from sqlalchemy.dialects.postgresql import insert
        else:
            from sqlalchemy.dialects.sqlite import insert
        session.execute(
            insert(Database)
            .values(name=name, owner_key_id=owner_key_id, created_at=utcnow())
            .on_conflict_do_nothing(index_elements=["name"])
        )

    # ------------------------------------------------------------------ reading

    def read_manifest(self, name: str, version: int) -> dict[str, Any]:
        return json.loads((self.version_path(name, version) / MANIFEST).read_text())

    def archive(self, name: str, version: int) -> Path:
        """A ``.tar.gz`` of the version (top folder ``<name>-v<version>``), built once, cached."""
        source = self.version_path(name, version)
        if not (source / MANIFEST).is_file():
            raise FileNotFoundError(f"no published version {name}/{version}")
        target = self.archive_path(name, version)
        if target.is_file():
            return target
        target.parent.mkdir(parents=True, exist_ok=True)
        temporary = target.with_name(f".{target.name}.{uuid.uuid4().hex}.tmp")
        try:
            # Descriptors and tf-idf arrays barely compress: level 1 is ~9x faster than the
            # default 9 for a file 2% larger (measured on a 21 MB database).
            with tarfile.open(temporary, "w:gz", compresslevel=1) as tar:
                tar.add(source, arcname=f"{name}-v{int(version)}", filter=_normalized_member)
            os.replace(temporary, target)
        finally:
            temporary.unlink(missing_ok=True)
        return target

    def open_archive(self, name: str, version: int, *, cache_bytes: int) -> BinaryIO:
        """The version's ``.tar.gz``, open for reading, with the archive cache kept within
        ``cache_bytes`` (least recently used first out; 0 keeps nothing).

        The file is opened before any eviction, so a download in progress keeps reading an
        archive that another request evicts (POSIX keeps an unlinked open file).
        """
        path = self.archive(name, version)
        handle = open(path, "rb")  # noqa: SIM115 -- the caller streams and closes it
        try:
            # Last use in atime, so LRU order survives restarts; mtime stays the build time.
            os.utime(path, (time.time(), os.fstat(handle.fileno()).st_mtime))
            self._evict_archives(cache_bytes, current=path)
        except BaseException:
            handle.close()
            raise
        return handle

    def _evict_archives(self, cache_bytes: int, *, current: Path) -> None:
        entries = []
        for path in (self.root / "archives").glob("*/*.tar.gz"):
            try:
                info = path.stat()
            except FileNotFoundError:
                continue  # evicted by a concurrent request
            entries.append((info.st_atime, info.st_size, path))
        total = sum(size for _, size, _ in entries)
        # Oldest first; the archive being sent goes last, and only if alone it is too big.
        entries.sort(key=lambda entry: (entry[2] == current, entry[0]))
        for _, size, path in entries:
            if total <= cache_bytes:
                break
            path.unlink(missing_ok=True)
            total -= size


def _normalized_member(member: tarfile.TarInfo) -> tarfile.TarInfo:
    member.uid = member.gid = 0
    member.uname = member.gname = ""
    member.mode = 0o755 if member.isdir() else 0o644
    return member
