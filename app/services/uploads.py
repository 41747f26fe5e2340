"""Hostile-upload handling: safe extraction of zip and tar archives and image checks.

An uploaded archive is untrusted until every check below has passed:

- member names: UTF-8, no absolute paths, drive letters, ``..`` components or NUL bytes (zip
  slip); targets are re-checked after resolution to lie inside the destination;
- member content: only what the product reads is kept, photos and SfM model files
  (:func:`is_product_file`); an archive holding anything else is refused with the list of
  those names, and they are never written;
- member types: regular files and folders only; symbolic and hard links, devices and FIFOs are
  refused (a link could point anywhere on the host);
- zip bombs: the member count and the total *declared* uncompressed size are checked before
  anything is written, and the bytes actually written are counted while extracting, so a member
  that lies about its size is stopped at the limit. The limit is the smaller of
  ``MAX_UNCOMPRESSED_BYTES`` and ``MAX_COMPRESSION_RATIO`` times the archive's own size
  (:func:`extraction_limits`): photos do not compress, so an archive that expands much more
  than its model files can is a bomb;
- images: every photo's header is read and its pixel count checked before decoding, then it is
  decoded in full (a truncated or corrupt JPEG fails here, not later in a worker).

Files are created with ``O_EXCL``: a duplicated member name is refused instead of overwriting.
macOS archive metadata (``__MACOSX/``, ``._*``, ``.DS_Store``) is skipped. Every error is an
:class:`InputError` naming ``field`` (the request field) and the member at fault; the caller
removes the destination folder on error.

The HTTP body itself is capped while it streams in (``max_body_size`` of the app), before any of
this runs.
"""

from __future__ import annotations

import lzma
import os
import re
import shutil
import stat
import tarfile
import zipfile
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import IO

from app.config import Settings
from app.core.errors import InputError

_COPY_CHUNK = 1024 * 1024
_DRIVE = re.compile(r"^[A-Za-z]:")
# Archivers (macOS Finder, some tar builds) add these; they are never user data.
_SKIPPED_PARTS = frozenset({"__MACOSX", ".DS_Store", "Thumbs.db"})
COLMAP_MODEL_FILES = ("cameras", "images", "points3D")
# COLMAP 4.x writes these beside the classic three (app.core.sfm_io reads past them).
COLMAP_RIG_FILES = ("rigs", "frames")
TAR_FORMATS = ".tar, .tar.gz/.tgz, .tar.bz2, .tar.xz"
# Refused names listed in an error message at most.
_NAMES_SHOWN = 10
# Below this, an archive may expand by any ratio (a small model's text files compress well).
MIN_UNCOMPRESSED_BYTES = 16 * 1024**2


@dataclass(frozen=True)
class ExtractionLimits:
    max_members: int
    max_uncompressed_bytes: int
    # The setting to raise when the uncompressed limit is hit, for the error message.
    uncompressed_setting: str = "MAX_UNCOMPRESSED_BYTES"


def extraction_limits(settings: Settings, archive: IO[bytes]) -> ExtractionLimits:
    """The limits for ``archive`` (seekable): at most ``MAX_ARCHIVE_MEMBERS`` members and
    ``min(MAX_UNCOMPRESSED_BYTES, MAX_COMPRESSION_RATIO x its size)`` bytes once extracted
    (never below ``MIN_UNCOMPRESSED_BYTES``)."""
    size = archive.seek(0, os.SEEK_END)
    archive.seek(0)
    by_ratio = max(int(size * settings.max_compression_ratio), MIN_UNCOMPRESSED_BYTES)
    if by_ratio < settings.uncompressed_limit:
        return ExtractionLimits(
            max_members=settings.max_archive_members,
            max_uncompressed_bytes=by_ratio,
            uncompressed_setting=f"MAX_COMPRESSION_RATIO ({settings.max_compression_ratio:g} "
            f"times the archive's {size} bytes)",
        )
    return ExtractionLimits(
        max_members=settings.max_archive_members,
        max_uncompressed_bytes=settings.uncompressed_limit,
    )


def is_product_file(path: PurePosixPath) -> bool:
    """Whether the product reads a file of this name: a photo, or a file of an SfM model
    (COLMAP ``cameras``/``images``/``points3D``/``rigs``/``frames`` ``.bin``/``.txt`` and its
    ``database.db``; a Bundler ``.out`` and its ``list*.txt`` image list; an ``.nvm``)."""
    from app.core.features import IMAGE_SUFFIXES

    name = path.name
    lower = name.lower()
    suffix = path.suffix.lower()
    if suffix in IMAGE_SUFFIXES or suffix in (".nvm", ".out") or lower == "database.db":
        return True
    if suffix in (".bin", ".txt") and path.stem in COLMAP_MODEL_FILES + COLMAP_RIG_FILES:
        return True
    return suffix == ".txt" and (lower.startswith("list") or lower.endswith(".list.txt"))


def _refuse_unread_files(names: list[str], field: str) -> None:
    if not names:
        return
    shown = ", ".join(repr(name) for name in names[:_NAMES_SHOWN])
    more = f" and {len(names) - _NAMES_SHOWN} more" if len(names) > _NAMES_SHOWN else ""
    raise InputError(
        f"the archive holds {len(names)} file(s) that are neither photos nor SfM model files: "
        f"{shown}{more}; remove them (accepted: photos, a COLMAP model folder with its "
        "database.db, a Bundler .out with its list.txt, an .nvm file)",
        field=field,
        code="unexpected_files",
    )


@dataclass
class ExtractionReport:
    """What :func:`extract_archive` wrote: ``files`` relative to the destination, POSIX form."""

    format: str  # "zip" | "tar"
    files: list[str] = field(default_factory=list)
    members: int = 0
    bytes_written: int = 0


def member_path(name: str, *, field: str) -> PurePosixPath | None:
    """The safe relative path of archive member ``name``; None for entries to skip.

    Raises InputError for names that are not UTF-8, absolute paths, drive letters, ``..``
    components and NUL bytes. Backslashes count as separators (zip files written on Windows use
    them).
    """
    try:
        name.encode("utf-8")
    except UnicodeEncodeError as error:
        # tarfile decodes raw name bytes with surrogateescape; show them as the bytes they are.
        raw = name.encode("utf-8", "surrogateescape")
        raise InputError(
            f"archive member {raw!r} has a name that is not UTF-8; rename it (file and folder "
            "names must be UTF-8)",
            field=field,
        ) from error
    if "\x00" in name:
        raise InputError(f"archive member {name!r} has a NUL byte in its name", field=field)
    normalized = name.replace("\\", "/")
    if normalized.startswith("/") or _DRIVE.match(normalized):
        raise InputError(
            f"archive member {name!r} has an absolute path; members must be relative paths "
            "inside the archive",
            field=field,
            code="unsafe_archive",
        )
    parts = [part for part in normalized.split("/") if part not in ("", ".")]
    if any(len(part.encode()) > 255 for part in parts):
        raise InputError(
            f"archive member {name[:80]!r}... has a path component over 255 bytes", field=field
        )
    if ".." in parts:
        raise InputError(
            f"archive member {name!r} leaves the archive's folder ('..'); members must stay "
            "inside it",
            field=field,
            code="unsafe_archive",
        )
    if not parts or any(part in _SKIPPED_PARTS or part.startswith("._") for part in parts):
        return None
    return PurePosixPath(*parts)


def _target(destination: Path, relative: PurePosixPath, *, name: str, field: str) -> Path:
    target = destination.joinpath(*relative.parts)
    # Defence in depth: a folder created earlier in this extraction cannot be a link (links are
    # refused), but resolve anyway so no future change can write outside the destination.
    if not target.resolve().is_relative_to(destination.resolve()):
        raise InputError(
            f"archive member {name!r} resolves outside the archive's folder",
            field=field,
            code="unsafe_archive",
        )
    return target


class _ByteBudget:
    """Counts bytes written over the whole archive; raises at the limit (zip bombs)."""

    def __init__(self, limit: int, field: str, setting: str = "MAX_UNCOMPRESSED_BYTES") -> None:
        self.limit = limit
        self.setting = setting
        self.used = 0
        self.field = field

    def copy(self, source: IO[bytes], target: Path, *, name: str) -> int:
        written = 0
        try:
            with open(target, "xb") as out:
                while chunk := source.read(_COPY_CHUNK):
                    self.used += len(chunk)
                    written += len(chunk)
                    if self.used > self.limit:
                        raise InputError(
                            f"the archive expands to more than {self.limit} bytes (stopped at "
                            f"member {name!r}); split it or raise {self.setting}",
                            field=self.field,
                            code="archive_too_large",
                        )
                    out.write(chunk)
        except FileExistsError as error:
            raise InputError(
                f"archive member {name!r} appears twice (or clashes with a folder)",
                field=self.field,
                code="unsafe_archive",
            ) from error
        return written


def _check_count(count: int, limits: ExtractionLimits, field: str) -> None:
    if count > limits.max_members:
        raise InputError(
            f"the archive has more than {limits.max_members} members; split it or raise "
            "MAX_ARCHIVE_MEMBERS",
            field=field,
            code="archive_too_large",
        )


def _check_declared(total: int, limits: ExtractionLimits, field: str) -> None:
    if total > limits.max_uncompressed_bytes:
        raise InputError(
            f"the archive declares {total} uncompressed bytes, over the limit of "
            f"{limits.max_uncompressed_bytes}; split it or raise {limits.uncompressed_setting}",
            field=field,
            code="archive_too_large",
        )


def _mkdir(path: Path, *, name: str, field: str) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as error:
        raise InputError(
            f"archive member {name!r} is both a file and a folder",
            field=field,
            code="unsafe_archive",
        ) from error


def _extract_zip(
    source: IO[bytes], destination: Path, limits: ExtractionLimits, field: str
) -> ExtractionReport:
    report = ExtractionReport(format="zip")
    budget = _ByteBudget(limits.max_uncompressed_bytes, field, limits.uncompressed_setting)
    unread: list[str] = []
    try:
        archive = zipfile.ZipFile(source)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, OSError) as error:
        raise InputError(f"not a readable zip archive: {error}", field=field) from error
    with archive:
        infos = archive.infolist()
        _check_count(len(infos), limits, field)
        _check_declared(sum(info.file_size for info in infos), limits, field)
        for info in infos:
            report.members += 1
            file_type = stat.S_IFMT(info.external_attr >> 16)
            if info.flag_bits & 0x1:
                raise InputError(
                    f"archive member {info.filename!r} is encrypted; upload an unencrypted archive",
                    field=field,
                )
            # Unix mode bits live in the high word; no file type there means a plain entry.
            if file_type == stat.S_IFLNK:
                raise InputError(
                    f"archive member {info.filename!r} is a symbolic link; only regular files "
                    "and folders are accepted",
                    field=field,
                    code="unsafe_archive",
                )
            if file_type and file_type not in (stat.S_IFREG, stat.S_IFDIR):
                raise InputError(
                    f"archive member {info.filename!r} is a device or special file; only "
                    "regular files and folders are accepted",
                    field=field,
                    code="unsafe_archive",
                )
            relative = member_path(info.filename, field=field)
            if relative is None:
                continue
            if not info.is_dir() and not is_product_file(relative):
                unread.append(info.filename)
                continue
            target = _target(destination, relative, name=info.filename, field=field)
            if info.is_dir():
                _mkdir(target, name=info.filename, field=field)
                continue
            _mkdir(target.parent, name=info.filename, field=field)
            try:
                with archive.open(info) as member:
                    budget.copy(member, target, name=info.filename)
            # zipfile raises NotImplementedError for a compression method it cannot read.
            except (zipfile.BadZipFile, EOFError, OSError, NotImplementedError) as error:
                if isinstance(error, FileExistsError):
                    raise
                raise InputError(
                    f"archive member {info.filename!r} is corrupt: {error}", field=field
                ) from error
            report.files.append(relative.as_posix())
    _refuse_unread_files(unread, field)
    report.bytes_written = budget.used
    return report


# Leading bytes of files people upload by mistake instead of an archive.
_FILE_SIGNATURES = (
    (b"\xff\xd8\xff", "a JPEG image"),
    (b"\x89PNG\r\n\x1a\n", "a PNG image"),
    (b"II*\x00", "a TIFF image"),
    (b"MM\x00*", "a TIFF image"),
    (b"%PDF", "a PDF document"),
    (b"7z\xbc\xaf\x27\x1c", "a 7-Zip archive"),
    (b"Rar!", "a RAR archive"),
)


def _what_it_is(head: bytes) -> str:
    """``the upload`` named by its leading bytes where it is a common wrong file."""
    for signature, description in _FILE_SIGNATURES:
        if head.startswith(signature):
            return f"the upload ({description})"
    return "the upload"


def _tar_members(archive: tarfile.TarFile) -> Iterator[tarfile.TarInfo]:
    # Iterating reads one header at a time: a bomb of millions of members is stopped at the
    # limit instead of being listed in full first (getmembers()).
    member = archive.next()
    while member is not None:
        yield member
        member = archive.next()


def _extract_tar(
    source: IO[bytes], destination: Path, limits: ExtractionLimits, field: str
) -> ExtractionReport:
    report = ExtractionReport(format="tar")
    budget = _ByteBudget(limits.max_uncompressed_bytes, field, limits.uncompressed_setting)
    unread: list[str] = []
    declared = 0
    try:
        archive = tarfile.open(fileobj=source, mode="r:*")  # noqa: SIM115 -- closed below
    except (tarfile.TarError, EOFError, OSError) as error:
        # tarfile's own message lists each decompressor's failure: internals, not advice.
        source.seek(0)
        raise InputError(
            f"{_what_it_is(source.read(16))} is not a zip or tar archive; upload the photos "
            f"(one folder per place) as .zip or {TAR_FORMATS}",
            field=field,
        ) from error
    with archive:
        try:
            for member in _tar_members(archive):
                report.members += 1
                _check_count(report.members, limits, field)
                if member.issym() or member.islnk():
                    raise InputError(
                        f"archive member {member.name!r} is a link; only regular files and "
                        "folders are accepted",
                        field=field,
                        code="unsafe_archive",
                    )
                if not (member.isreg() or member.isdir()):
                    raise InputError(
                        f"archive member {member.name!r} is a device or special file; only "
                        "regular files and folders are accepted",
                        field=field,
                        code="unsafe_archive",
                    )
                declared += member.size
                _check_declared(declared, limits, field)
                relative = member_path(member.name, field=field)
                if relative is None:
                    continue
                if member.isreg() and not is_product_file(relative):
                    unread.append(member.name)
                    continue
                target = _target(destination, relative, name=member.name, field=field)
                if member.isdir():
                    _mkdir(target, name=member.name, field=field)
                    continue
                _mkdir(target.parent, name=member.name, field=field)
                data = archive.extractfile(member)
                assert data is not None  # regular members always have data
                with data:
                    budget.copy(data, target, name=member.name)
                report.files.append(relative.as_posix())
        except (tarfile.TarError, EOFError, zlib.error, lzma.LZMAError, OSError) as error:
            # Decompressors report corrupt streams as OSError without an errno; an OSError with
            # one is the host's (disk full, ...), not the upload's fault.
            if isinstance(error, OSError) and error.errno is not None:
                raise
            raise InputError(
                f"the tar archive is corrupt or truncated: {error}", field=field
            ) from error
    _refuse_unread_files(unread, field)
    report.bytes_written = budget.used
    return report


def extract_archive(
    source: IO[bytes], destination: Path, *, limits: ExtractionLimits, field: str = "archive"
) -> ExtractionReport:
    """Extract a zip or tar (optionally gzip/bzip2/xz-compressed) archive into ``destination``.

    ``source`` must be seekable (an upload's spooled temporary file, an open file). The
    destination must be an empty or absent folder; on InputError it holds a partial extraction
    that the caller removes.
    """
    destination.mkdir(parents=True, exist_ok=True)
    source.seek(0)
    if zipfile.is_zipfile(source):
        source.seek(0)
        return _extract_zip(source, destination, limits, field)
    source.seek(0)
    return _extract_tar(source, destination, limits, field)


# --------------------------------------------------------------------------- dataset layout


@dataclass
class Place:
    name: str
    folder: Path
    images: list[Path]


@dataclass
class DatasetLayout:
    """Places (folders with photos) and the optional SfM model found in an extracted archive."""

    root: Path
    places: list[Place]
    model_path: Path | None = None
    model_format: str | None = None  # "colmap" | "bundler" | "nvm"

    @property
    def image_count(self) -> int:
        return sum(len(place.images) for place in self.places)


def _is_colmap_model(folder: Path) -> bool:
    names = {p.name for p in folder.iterdir() if p.is_file()}
    return all(f"{stem}.bin" in names or f"{stem}.txt" in names for stem in COLMAP_MODEL_FILES)


def _find_models(root: Path) -> list[tuple[str, Path]]:
    models: list[tuple[str, Path]] = []
    for folder, _dirs, files in os.walk(root):
        here = Path(folder)
        if _is_colmap_model(here):
            models.append(("colmap", here))
        for name in files:
            if name.lower() == "bundle.out":
                models.append(("bundler", here / name))
            elif name.lower().endswith(".nvm"):
                models.append(("nvm", here / name))
    return sorted(models, key=lambda item: str(item[1]))


def detect_layout(
    root: Path, *, image_suffixes: tuple[str, ...], field: str = "archive"
) -> DatasetLayout:
    """Find the places and the model of an extracted archive under ``root``.

    A place is a top-level folder with photos directly inside (its name is the place's name).
    When the archive wraps everything in one folder without photos of its own, that folder is
    the top level. At most one SfM model: a COLMAP folder (``cameras``, ``images``,
    ``points3D`` as .bin or .txt, with the ``database.db`` of its features beside them), a
    Bundler ``bundle.out`` (with its image list beside it) or an ``.nvm`` file.
    """

    def is_image(path: Path) -> bool:
        return path.is_file() and path.suffix.lower() in image_suffixes

    top = root
    while True:
        entries = [p for p in top.iterdir()]
        if (
            len(entries) == 1
            and entries[0].is_dir()
            and not any(is_image(p) for p in entries[0].iterdir())
            and not _is_colmap_model(entries[0])
        ):
            top = entries[0]
            continue
        break

    loose = sorted(p.name for p in top.iterdir() if is_image(p))
    if loose:
        raise InputError(
            f"photos must be in one folder per place; found {len(loose)} at the top level of the "
            f"archive (e.g. {loose[0]!r})",
            field=field,
            code="bad_layout",
        )
    models = _find_models(top)
    if len(models) > 1:
        listed = ", ".join(str(path.relative_to(top)) for _kind, path in models)
        raise InputError(
            f"the archive holds {len(models)} SfM models ({listed}); include at most one",
            field=field,
            code="bad_layout",
        )
    places = []
    for folder in sorted(p for p in top.iterdir() if p.is_dir()):
        images = sorted(p for p in folder.iterdir() if is_image(p))
        if images:
            places.append(Place(name=folder.name, folder=folder, images=images))
    if not places:
        raise InputError(
            "no photos found: the archive must hold one folder per place with photos "
            f"({', '.join(image_suffixes)})",
            field=field,
            code="no_images",
        )
    layout = DatasetLayout(root=top, places=places)
    if models:
        layout.model_format, layout.model_path = models[0]
    return layout


def check_images(layout: DatasetLayout, *, max_pixels: int, field: str = "archive") -> None:
    """Decode every photo with the pixel limit (header first, then all of the data)."""
    from app.core.features import decode_gray

    for place in layout.places:
        for image in place.images:
            name = image.relative_to(layout.root).as_posix()
            try:
                # reduce_to: JPEGs decode at a fraction of their size by DCT scaling, which
                # still reads the whole stream, so truncation is still found.
                decode_gray(image, max_pixels=max_pixels, name=name, reduce_to=64)
            except InputError as error:
                raise InputError(error.message, field=field, code=error.code) from error


def check_model(layout: DatasetLayout, *, field: str = "archive") -> int:
    """Parse the SfM model (if any) and check that its images are among the photos.

    Returns the number of 3D points. The check is by file name, a necessary condition of the
    index's own matching (by ``place/file`` or by a unique file name), so a model of other photos
    is refused here instead of failing the index job later.
    """
    if layout.model_path is None:
        return 0
    from app.core.sfm_io import read_model

    base = layout.root.parent
    where = layout.model_path.relative_to(base).as_posix()
    try:
        model = read_model(layout.model_path)
    except InputError as error:
        message = error.message.replace(f"{base}/", "")
        raise InputError(f"SfM model {where}: {message}", field=field, code=error.code) from error
    photos = {image.name for place in layout.places for image in place.images}
    missing = sorted({PurePosixPath(name).name for name in model.image_names()} - photos)
    if missing:
        shown = ", ".join(missing[:5]) + (" ..." if len(missing) > 5 else "")
        raise InputError(
            f"SfM model {where} has {len(missing)} image(s) that are not among the uploaded "
            f"photos: {shown}",
            field=field,
            code="model_mismatch",
        )
    return int(model.num_points)


def remove_tree(path: Path) -> None:
    """Remove ``path`` (a folder or file) if it exists; never follows links out of it."""
    if path.is_symlink() or path.is_file():
        path.unlink(missing_ok=True)
    elif path.exists():
        shutil.rmtree(path, ignore_errors=True)
