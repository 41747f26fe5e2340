"""Archive extraction and image checks refuse hostile uploads (unit level, no app).

The API tests (test_datasets.py) check the same cases end to end, including that nothing is
left on disk or in the database.
"""

from __future__ import annotations

import io
import struct
import tarfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from app.core.errors import InputError
from app.core.features import IMAGE_SUFFIXES
from app.services.uploads import (
    ExtractionLimits,
    _ByteBudget,
    check_images,
    check_model,
    detect_layout,
    extract_archive,
    member_path,
)

LIMITS = ExtractionLimits(max_members=50, max_uncompressed_bytes=1_000_000)


def jpeg_bytes(width: int = 64, height: int = 48, seed: int = 0) -> bytes:
    pixels = np.random.default_rng(seed).integers(0, 255, (height, width, 3), dtype=np.uint8)
    out = io.BytesIO()
    Image.fromarray(pixels).save(out, format="JPEG", quality=90)
    return out.getvalue()


def make_zip(members: dict[str, bytes]) -> io.BytesIO:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    out.seek(0)
    return out


def make_tar(members: list[tarfile.TarInfo | tuple[str, bytes]], mode: str = "w:gz") -> io.BytesIO:
    out = io.BytesIO()
    with tarfile.open(fileobj=out, mode=mode) as archive:
        for member in members:
            if isinstance(member, tarfile.TarInfo):
                archive.addfile(member)
            else:
                name, data = member
                info = tarfile.TarInfo(name)
                info.size = len(data)
                archive.addfile(info, io.BytesIO(data))
    out.seek(0)
    return out


def extract_error(source: io.BytesIO, tmp_path: Path, limits: ExtractionLimits = LIMITS) -> str:
    with pytest.raises(InputError) as caught:
        extract_archive(source, tmp_path / "out", limits=limits)
    assert caught.value.field == "archive"
    return caught.value.message


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("place/a.jpg", "place/a.jpg"),
        ("./place//a.jpg", "place/a.jpg"),
        ("place\\a.jpg", "place/a.jpg"),
        ("__MACOSX/place/._a.jpg", None),
        ("place/.DS_Store", None),
        ("place/", "place"),
    ],
)
def test_member_path_normalizes(name: str, expected: str | None) -> None:
    result = member_path(name, field="archive")
    assert (result.as_posix() if result is not None else None) == expected


@pytest.mark.parametrize(
    "name", ["../evil.jpg", "place/../../evil.jpg", "/etc/passwd", "C:/evil.jpg", "..\\evil.jpg"]
)
def test_zip_slip_is_refused(name: str, tmp_path: Path) -> None:
    message = extract_error(make_zip({"place/a.jpg": b"x", name: b"evil"}), tmp_path)
    assert repr(name) in message
    assert not (tmp_path / "evil.jpg").exists()


def test_tar_slip_is_refused(tmp_path: Path) -> None:
    message = extract_error(make_tar([("place/../../x.jpg", b"evil")]), tmp_path)
    assert "'..'" in message


def test_zip_symlink_is_refused(tmp_path: Path) -> None:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as archive:
        info = zipfile.ZipInfo("place/link.jpg")
        info.external_attr = 0o120777 << 16  # S_IFLNK
        archive.writestr(info, "/etc/passwd")
    out.seek(0)
    assert "symbolic link" in extract_error(out, tmp_path)


@pytest.mark.parametrize(
    "kind", [tarfile.SYMTYPE, tarfile.LNKTYPE, tarfile.CHRTYPE, tarfile.FIFOTYPE]
)
def test_tar_links_and_devices_are_refused(kind: bytes, tmp_path: Path) -> None:
    info = tarfile.TarInfo("place/special")
    info.type = kind
    info.linkname = "/etc/passwd"
    message = extract_error(make_tar([("place/a.jpg", b"x"), info]), tmp_path)
    assert "'place/special'" in message


def test_member_count_is_limited(tmp_path: Path) -> None:
    members = {f"place/{i}.jpg": b"x" for i in range(LIMITS.max_members + 1)}
    assert "more than 50 members" in extract_error(make_zip(members), tmp_path)
    tar = make_tar(list(members.items()))
    assert "more than 50 members" in extract_error(tar, tmp_path / "tar")


def test_zip_bomb_declared_size_is_refused_before_writing(tmp_path: Path) -> None:
    # 5 MB of zeros deflate to a few kB: the upload is small, the content is not.
    bomb = make_zip({"place/zeros.jpg": bytes(5_000_000)})
    assert len(bomb.getvalue()) < 20_000
    message = extract_error(bomb, tmp_path)
    assert "declares 5000000 uncompressed bytes" in message
    assert not list((tmp_path / "out").rglob("*.jpg"))


def test_tar_bomb_is_refused(tmp_path: Path) -> None:
    bomb = make_tar([("place/zeros.jpg", bytes(3_000_000))], mode="w:xz")
    assert "uncompressed bytes" in extract_error(bomb, tmp_path)


def test_zip_lying_about_its_sizes_is_refused(tmp_path: Path) -> None:
    # Patch the declared uncompressed size in the central directory down to 10 bytes: the
    # declared total passes, the real content does not (zipfile stops at the declared size and
    # the CRC no longer matches, or the byte budget stops it).
    archive = bytearray(make_zip({"place/zeros.jpg": bytes(2_000_000)}).getvalue())
    central = archive.rfind(b"PK\x01\x02")
    struct.pack_into("<I", archive, central + 24, 10)
    local = archive.find(b"PK\x03\x04")
    struct.pack_into("<I", archive, local + 22, 10)
    extract_error(io.BytesIO(bytes(archive)), tmp_path)


def test_actual_bytes_are_counted(tmp_path: Path) -> None:
    # zipfile and tarfile read no more than a member declares, so the declared totals above are
    # the first line; the byte budget counts what is really written, whatever a reader (or a
    # future archive format) does, and stops at the limit.
    budget = _ByteBudget(1_000_000, "archive")
    budget.copy(io.BytesIO(bytes(600_000)), tmp_path / "a", name="a")
    with pytest.raises(InputError, match="expands to more than 1000000 bytes"):
        budget.copy(io.BytesIO(bytes(600_000)), tmp_path / "b", name="b")
    assert budget.used <= 1_000_000 + 1024 * 1024
    assert (tmp_path / "b").stat().st_size < 600_000


def test_duplicate_members_are_refused(tmp_path: Path) -> None:
    tar = make_tar([("place/a.jpg", b"one"), ("place/a.jpg", b"two")], mode="w")
    assert "appears twice" in extract_error(tar, tmp_path)


def test_not_an_archive(tmp_path: Path) -> None:
    assert "not a zip or tar archive" in extract_error(io.BytesIO(b"hello world" * 100), tmp_path)


def test_a_photo_uploaded_as_the_archive_is_named_without_tarfile_internals(
    tmp_path: Path,
) -> None:
    # Issue 14: a JPEG as the archive answered "method gz: ReadError('not a gzip file') ...".
    message = extract_error(io.BytesIO(jpeg_bytes()), tmp_path)
    assert message.startswith("the upload (a JPEG image) is not a zip or tar archive")
    assert ".zip" in message and ".tar.gz" in message
    assert "ReadError" not in message and "method" not in message


def test_truncated_tar_gz(tmp_path: Path) -> None:
    data = make_tar([("place/a.jpg", jpeg_bytes())]).getvalue()
    extract_error(io.BytesIO(data[: len(data) // 2]), tmp_path)


def test_layout_places_and_model(tmp_path: Path) -> None:
    archive = make_zip(
        {
            "upload/lund/a.jpg": jpeg_bytes(seed=1),
            "upload/lund/b.JPG": jpeg_bytes(seed=2),
            "upload/sacre/c.png": jpeg_bytes(seed=3),
            "upload/model/cameras.bin": b"",
            "upload/model/images.bin": b"",
            "upload/model/points3D.bin": b"",
            "upload/model/database.db": b"",
        }
    )
    report = extract_archive(archive, tmp_path / "out", limits=LIMITS)
    assert report.format == "zip" and len(report.files) == 7
    layout = detect_layout(tmp_path / "out", image_suffixes=IMAGE_SUFFIXES)
    assert [(p.name, [i.name for i in p.images]) for p in layout.places] == [
        ("lund", ["a.jpg", "b.JPG"]),
        ("sacre", ["c.png"]),
    ]
    assert layout.model_format == "colmap"
    assert layout.model_path == tmp_path / "out" / "upload" / "model"
    assert layout.image_count == 3


def test_layout_refuses_loose_photos_and_two_models(tmp_path: Path) -> None:
    extract_archive(make_zip({"a.jpg": b"x", "p/b.jpg": b"x"}), tmp_path / "a", limits=LIMITS)
    with pytest.raises(InputError, match="one folder per place"):
        detect_layout(tmp_path / "a", image_suffixes=IMAGE_SUFFIXES)
    extract_archive(
        make_zip({"p/b.jpg": b"x", "m/x.nvm": b"", "n/bundle.out": b""}),
        tmp_path / "b",
        limits=LIMITS,
    )
    with pytest.raises(InputError, match="2 SfM models"):
        detect_layout(tmp_path / "b", image_suffixes=IMAGE_SUFFIXES)
    extract_archive(make_zip({"p/": b""}), tmp_path / "c", limits=LIMITS)
    with pytest.raises(InputError, match="no photos found"):
        detect_layout(tmp_path / "c", image_suffixes=IMAGE_SUFFIXES)


def huge_png_header(width: int, height: int) -> bytes:
    """A PNG whose header declares ``width`` x ``height``: a decompression bomb's calling card."""
    import zlib

    def chunk(kind: bytes, body: bytes) -> bytes:
        return (
            struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
        )

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(b"\0" * 64))


@pytest.mark.parametrize(
    ("data", "code"),
    [
        (jpeg_bytes(320, 240)[:1500], "unreadable_image"),  # truncated JPEG
        (huge_png_header(30_000, 30_000), "image_too_large"),
        (b"not an image at all", "unreadable_image"),
    ],
    ids=["truncated-jpeg", "huge-dimensions", "garbage"],
)
def test_check_images_refuses_bad_photos(data: bytes, code: str, tmp_path: Path) -> None:
    place = tmp_path / "out" / "place"
    place.mkdir(parents=True)
    (place / "good.jpg").write_bytes(jpeg_bytes())
    (place / "bad.png").write_bytes(data)
    layout = detect_layout(tmp_path / "out", image_suffixes=IMAGE_SUFFIXES)
    with pytest.raises(InputError) as caught:
        check_images(layout, max_pixels=50_000_000)
    assert caught.value.field == "archive"
    assert caught.value.code == code
    assert "place/bad.png" in caught.value.message


def test_check_images_accepts_good_photos(tmp_path: Path) -> None:
    place = tmp_path / "out" / "place"
    place.mkdir(parents=True)
    (place / "a.jpg").write_bytes(jpeg_bytes(640, 480))
    check_images(detect_layout(tmp_path / "out", image_suffixes=IMAGE_SUFFIXES), max_pixels=400_000)
    with pytest.raises(InputError, match="over the limit of 300000 pixels"):
        check_images(
            detect_layout(tmp_path / "out", image_suffixes=IMAGE_SUFFIXES), max_pixels=300_000
        )


def write_text_model(folder: Path, image_name: str) -> None:
    """A one-camera, one-image, one-point COLMAP text model."""
    folder.mkdir(parents=True)
    (folder / "cameras.txt").write_text("1 SIMPLE_PINHOLE 64 48 50 32 24\n")
    (folder / "images.txt").write_text(f"1 1 0 0 0 0 0 0 1 {image_name}\n10.5 10.5 1\n")
    (folder / "points3D.txt").write_text("1 0.1 0.2 1.5 255 255 255 0.5 1 0\n")


def test_check_model_accepts_its_photos_and_refuses_others(tmp_path: Path) -> None:
    root = tmp_path / "out" / "upload"
    (root / "place").mkdir(parents=True)
    (root / "place" / "a.jpg").write_bytes(jpeg_bytes())
    write_text_model(root / "model", "a.jpg")
    layout = detect_layout(tmp_path / "out", image_suffixes=IMAGE_SUFFIXES)
    assert (layout.model_format, check_model(layout)) == ("colmap", 1)

    other = tmp_path / "other" / "upload"
    (other / "place").mkdir(parents=True)
    (other / "place" / "a.jpg").write_bytes(jpeg_bytes())
    write_text_model(other / "model", "zz.jpg")
    with pytest.raises(InputError) as caught:
        check_model(detect_layout(tmp_path / "other", image_suffixes=IMAGE_SUFFIXES))
    assert (caught.value.code, caught.value.field) == ("model_mismatch", "archive")
    assert "upload/model" in caught.value.message and "zz.jpg" in caught.value.message


def test_check_model_refuses_a_corrupt_model_without_leaking_paths(tmp_path: Path) -> None:
    root = tmp_path / "out" / "upload"
    (root / "place").mkdir(parents=True)
    (root / "place" / "a.jpg").write_bytes(jpeg_bytes())
    write_text_model(root / "model", "a.jpg")
    (root / "model" / "cameras.txt").write_text("1 NOT_A_MODEL x y\n")
    with pytest.raises(InputError) as caught:
        check_model(detect_layout(tmp_path / "out", image_suffixes=IMAGE_SUFFIXES))
    assert caught.value.field == "archive"
    assert caught.value.message.startswith("SfM model upload/model: ")
    assert str(tmp_path) not in caught.value.message
