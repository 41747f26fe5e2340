"""Hostile uploads are refused with a 4xx naming the field, and leave nothing behind: no files
under the artifact store, no rows in the database."""

from __future__ import annotations

import asyncio
import io
import json
import tarfile
import zipfile
from collections.abc import Callable

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from tests.api.conftest import row_counts, storage_entries
from tests.api.test_uploads import huge_png_header, jpeg_bytes


def _zip(members: dict[str, bytes]) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return out.getvalue()


def zip_slip() -> bytes:
    return _zip({"place/a.jpg": jpeg_bytes(), "../../escaped.jpg": jpeg_bytes()})


def zip_absolute() -> bytes:
    return _zip({"place/a.jpg": jpeg_bytes(), "/tmp/escaped.jpg": jpeg_bytes()})


def zip_bomb() -> bytes:
    # 65 MB of zeros: about 65 kB compressed, over MAX_UNCOMPRESSED_BYTES (64 MB) expanded.
    return _zip({"place/a.jpg": jpeg_bytes(), "place/zeros.jpg": bytes(65 * 1024**2)})


def ratio_bomb() -> bytes:
    # 40 MB of zeros in about 40 kB: under MAX_UNCOMPRESSED_BYTES (64 MB), but a thousand times
    # its own size, which no photo archive reaches (MAX_COMPRESSION_RATIO).
    return _zip({"place/a.jpg": jpeg_bytes(), "place/zeros.jpg": bytes(40 * 1024**2)})


def tar_name_not_utf8() -> bytes:
    out = io.BytesIO()
    with tarfile.open(fileobj=out, mode="w", format=tarfile.GNU_FORMAT, encoding="latin-1") as tar:
        data = jpeg_bytes()
        info = tarfile.TarInfo("caf\xe9/a.jpg")  # written as the Latin-1 byte 0xE9
        info.size = len(data)
        tar.addfile(info, io.BytesIO(data))
    return out.getvalue()


def too_many_members() -> bytes:
    return _zip({f"place/{i}.jpg": b"x" for i in range(201)})


def tar_symlink() -> bytes:
    out = io.BytesIO()
    with tarfile.open(fileobj=out, mode="w:gz") as archive:
        data = jpeg_bytes()
        info = tarfile.TarInfo("place/a.jpg")
        info.size = len(data)
        archive.addfile(info, io.BytesIO(data))
        link = tarfile.TarInfo("place/passwd.jpg")
        link.type = tarfile.SYMTYPE
        link.linkname = "/etc/passwd"
        archive.addfile(link)
    return out.getvalue()


def truncated_jpeg() -> bytes:
    return _zip({"place/a.jpg": jpeg_bytes(seed=1), "place/b.jpg": jpeg_bytes(640, 480)[:2000]})


def huge_dimensions() -> bytes:
    return _zip({"place/a.jpg": jpeg_bytes(), "place/bomb.png": huge_png_header(40_000, 40_000)})


def model_of_other_photos() -> bytes:
    return _zip(
        {
            "place/a.jpg": jpeg_bytes(),
            "model/cameras.txt": b"1 SIMPLE_PINHOLE 64 48 50 32 24\n",
            "model/images.txt": b"1 1 0 0 0 0 0 0 1 elsewhere.jpg\n10.5 10.5 1\n",
            "model/points3D.txt": b"1 0.1 0.2 1.5 255 255 255 0.5 1 0\n",
        }
    )


def not_an_archive() -> bytes:
    return b"just some text, neither zip nor tar\n" * 50


def no_photos() -> bytes:
    return _zip({"place/": b""})


def files_nobody_reads() -> bytes:
    # A zip inside the zip and other junk beside real photos: refused, none of it is stored.
    return _zip(
        {
            "place/a.jpg": jpeg_bytes(seed=1),
            "place/inner.zip": _zip({"x.bin": b"\0" * 1000}),
            "place/notes.docx": b"junk" * 1000,
        }
    )


CASES: list[tuple[Callable[[], bytes], int, str]] = [
    (zip_slip, 422, "unsafe_archive"),
    (zip_absolute, 422, "unsafe_archive"),
    (zip_bomb, 413, "archive_too_large"),
    (ratio_bomb, 413, "archive_too_large"),
    (tar_name_not_utf8, 422, "invalid_input"),
    (too_many_members, 413, "archive_too_large"),
    (tar_symlink, 422, "unsafe_archive"),
    (truncated_jpeg, 422, "unreadable_image"),
    (huge_dimensions, 422, "image_too_large"),
    (model_of_other_photos, 422, "model_mismatch"),
    (not_an_archive, 422, "invalid_input"),
    (no_photos, 422, "no_images"),
    (files_nobody_reads, 422, "unexpected_files"),
]


@pytest.mark.parametrize(("make", "status", "code"), CASES, ids=[c[0].__name__ for c in CASES])
def test_hostile_upload_is_refused_and_leaves_nothing(
    client: TestClient, settings: Settings, make: Callable[[], bytes], status: int, code: str
) -> None:
    rows_before = row_counts(client)
    files_before = storage_entries(settings)
    response = client.post(
        "/datasets",
        files={"archive": ("upload.bin", make(), "application/octet-stream")},
        data={"name": "hostile"},
    )
    assert response.status_code == status, response.text
    error = response.json()["error"]
    assert (error["code"], error["field"]) == (code, "archive")
    assert row_counts(client) == rows_before
    assert storage_entries(settings) == files_before
    assert not list(settings.artifacts_dir.parent.rglob("escaped.jpg"))


def test_body_over_the_upload_limit_is_413(client: TestClient, settings: Settings) -> None:
    rows_before = row_counts(client)
    files_before = storage_entries(settings)
    oversized = bytes(settings.max_upload_bytes + 2 * 1024**2)
    response = client.post(
        "/datasets",
        files={"archive": ("big.zip", oversized, "application/zip")},
        data={"name": "big"},
    )
    assert response.status_code == 413, response.text
    assert response.json()["error"]["code"] == "payload_too_large"
    assert row_counts(client) == rows_before
    assert storage_entries(settings) == files_before


def test_streamed_body_is_cut_off_at_the_limit(client: TestClient, settings: Settings) -> None:
    """Without a Content-Length (a chunked upload) the bytes are counted as they arrive and
    the request is cut off at the limit. Driven at the ASGI level: the test client would read
    a streamed body into memory before sending it."""
    rows_before = row_counts(client)
    files_before = storage_entries(settings)
    head = (
        b'--xyz\r\nContent-Disposition: form-data; name="name"\r\n\r\nbig\r\n'
        b'--xyz\r\nContent-Disposition: form-data; name="archive"; filename="a.zip"\r\n'
        b"Content-Type: application/zip\r\n\r\n"
    )
    chunk = bytes(1024 * 1024)
    sent = 0
    messages: list[dict] = []

    async def receive() -> dict:
        nonlocal sent
        if sent == 0:
            sent += len(head)
            return {"type": "http.request", "body": head, "more_body": True}
        if sent > 4 * settings.max_upload_bytes:  # far past the limit, if it were read
            return {"type": "http.request", "body": b"", "more_body": False}
        sent += len(chunk)
        return {"type": "http.request", "body": chunk, "more_body": True}

    async def send(message: dict) -> None:
        messages.append(message)

    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": "POST",
        "scheme": "http",
        "path": "/datasets",
        "raw_path": b"/datasets",
        "root_path": "",
        "query_string": b"",
        "server": ("testserver", 80),
        "client": ("127.0.0.1", 1),
        "headers": [
            (b"host", b"testserver"),
            (b"content-type", b"multipart/form-data; boundary=xyz"),
        ],
        "state": {},
    }
    asyncio.run(client.app(scope, receive, send))  # type: ignore[arg-type]
    start = next(m for m in messages if m["type"] == "http.response.start")
    body = b"".join(m.get("body", b"") for m in messages if m["type"] == "http.response.body")
    assert start["status"] == 413, body
    assert json.loads(body)["error"]["code"] == "payload_too_large"
    assert sent <= settings.max_upload_bytes + 2 * 1024**2 + len(chunk)
    assert row_counts(client) == rows_before
    assert storage_entries(settings) == files_before


def test_refusals_name_what_is_wrong(client: TestClient) -> None:
    """The messages name the member at fault (as raw bytes when its name is not UTF-8) and list
    the files nobody reads."""

    def refusal(archive: bytes) -> str:
        response = client.post(
            "/datasets", files={"archive": ("a.bin", archive)}, data={"name": "hostile"}
        )
        assert response.status_code in (413, 422), response.text
        return response.json()["error"]["message"]

    assert "b'caf\\xe9/a.jpg'" in refusal(tar_name_not_utf8())
    message = refusal(files_nobody_reads())
    assert "2 file(s)" in message and "'place/inner.zip'" in message
    assert "'place/notes.docx'" in message and "a.jpg" not in message
    assert "MAX_COMPRESSION_RATIO" in refusal(ratio_bomb())
