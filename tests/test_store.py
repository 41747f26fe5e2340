"""Versioned artifacts: numbering, checksums, read-only versions, concurrent publishers,
leftovers of a publisher that died, download archives. SQLite and PostgreSQL."""

# ruff: noqa: F811 -- pytest fixtures imported from tests.backends are redefined as arguments

from __future__ import annotations

import hashlib
import stat
import subprocess
import tarfile
import threading
from pathlib import Path

import pytest
from sqlalchemy import select

from app.config import Settings
from app.models import Database, Version
from app.store import MANIFEST, ArtifactStore, content_checksum
from tests.backends import (  # noqa: F401 -- fixtures
    database_url,
    postgres_database,
    postgres_url,
    session_maker,
    settings,
)


def _stage(store: ArtifactStore, files: dict[str, bytes]) -> Path:
    staging = store.staging_dir()
    for name, data in files.items():
        (staging / name).parent.mkdir(parents=True, exist_ok=True)
        (staging / name).write_bytes(data)
    return staging


def _manifest(label: str) -> dict:
    return {
        "dataset_id": "d-1",
        "kind": "keyframes",
        "method": "greedy",
        "params": {"cover_number": 1},
        "statistics": {"label": label},
    }


def test_checksum_matches_sha256sum(tmp_path: Path) -> None:
    files = {"a.bin": b"x" * 1000, "a-b.txt": b"hello", "a/b.txt": b"nested", "z/y/x": b""}
    for name, data in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(data)
    (tmp_path / MANIFEST).write_text("{}")  # excluded from both numbers
    names = sorted(files)
    listing = subprocess.run(
        ["sha256sum", *names], cwd=tmp_path, capture_output=True, check=True
    ).stdout
    expected = "sha256:" + hashlib.sha256(listing).hexdigest()
    assert content_checksum(tmp_path) == (expected, sum(len(d) for d in files.values()))


def test_publish_numbers_versions_and_freezes_them(settings: Settings, session_maker) -> None:
    store = ArtifactStore(settings.artifacts_dir)
    with session_maker() as session:
        first = store.publish_version(
            session=session,
            name="door",
            staging=_stage(store, {"images.txt": b"1", "model/points.bin": b"p" * 10}),
            manifest=_manifest("first"),
            job_id="job-1",
        )
        second = store.publish_version(
            session=session,
            name="door",
            staging=_stage(store, {"images.txt": b"2"}),
            manifest=_manifest("second"),
            job_id="job-2",
        )
        other = store.publish_version(
            session=session, name="castle", staging=_stage(store, {"x": b"x"}), manifest={}
        )
    assert (first.version, second.version, other.version) == (1, 2, 1)
    with session_maker() as session:
        assert session.scalars(select(Database.name).order_by(Database.name)).all() == [
            "castle",
            "door",
        ]
    path = store.version_path("door", 1)
    assert Path(first.path) == path
    manifest = store.read_manifest("door", 1)
    assert manifest["version"] == 1 and manifest["name"] == "door"
    assert manifest["statistics"] == {"label": "first"} and manifest["job_id"] == "job-1"
    assert (manifest["checksum"], manifest["size_bytes"]) == content_checksum(path)
    assert first.size_bytes == 11
    # Published versions are read-only, files and folders.
    for item in [path, *path.rglob("*")]:
        assert stat.S_IMODE(item.stat().st_mode) & 0o222 == 0, item
    with pytest.raises(ValueError, match="refusing"):
        store.discard(path)
    assert list(store.staging_root.iterdir()) == []


def test_staging_outside_the_root_is_refused(settings: Settings, session_maker, tmp_path) -> None:
    store = ArtifactStore(settings.artifacts_dir)
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    with session_maker() as session, pytest.raises(ValueError, match="not inside"):
        store.publish_version(session=session, name="n", staging=outside, manifest={})


def test_uncommitted_publish_leaves_no_version_and_its_number_is_reused(
    settings: Settings, session_maker
) -> None:
    """A publisher that dies after its rename and before its commit leaves a folder that no
    row points to; readers (who list rows) never see it, and the next publisher replaces it."""
    store = ArtifactStore(settings.artifacts_dir)
    with session_maker() as session:
        store.publish_version(
            session=session,
            name="n",
            staging=_stage(store, {"half": b"old"}),
            manifest={},
            commit=False,
        )
        session.rollback()
    assert store.version_path("n", 1).is_dir()
    with session_maker() as session:
        assert session.scalars(select(Version)).all() == []
        version = store.publish_version(
            session=session, name="n", staging=_stage(store, {"whole": b"new"}), manifest={}
        )
    assert version.version == 1
    assert sorted(p.name for p in store.version_path("n", 1).iterdir()) == [MANIFEST, "whole"]


def test_concurrent_publishers_get_consecutive_complete_versions(
    settings: Settings, session_maker
) -> None:
    store = ArtifactStore(settings.artifacts_dir)
    parties = 4
    barrier = threading.Barrier(parties)
    results: dict[int, int] = {}
    errors: list[BaseException] = []

    def publish(index: int) -> None:
        staging = _stage(store, {f"part-{i}": bytes([index]) * 5000 for i in range(10)})
        try:
            with session_maker() as session:
                barrier.wait()
                version = store.publish_version(
                    session=session,
                    name="race",
                    staging=staging,
                    manifest=_manifest(str(index)),
                    job_id=f"job-{index}",
                )
                results[index] = version.version
        except BaseException as error:  # noqa: BLE001 -- reported by the main thread
            errors.append(error)

    threads = [threading.Thread(target=publish, args=(i,)) for i in range(parties)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    assert sorted(results.values()) == list(range(1, parties + 1))
    for index, number in results.items():
        path = store.version_path("race", number)
        assert store.read_manifest("race", number)["statistics"] == {"label": str(index)}
        assert sorted(p.name for p in path.iterdir()) == sorted(
            [MANIFEST] + [f"part-{i}" for i in range(10)]
        )
        assert all((path / f"part-{i}").read_bytes() == bytes([index]) * 5000 for i in range(10))


def test_archive_holds_the_version_and_is_cached(settings: Settings, session_maker) -> None:
    store = ArtifactStore(settings.artifacts_dir)
    files = {"images.txt": b"a\nb\n", "model/points3D.bin": bytes(range(256))}
    with session_maker() as session:
        store.publish_version(
            session=session, name="door", staging=_stage(store, files), manifest={}
        )
    archive = store.archive("door", 1)
    with tarfile.open(archive) as tar:
        contents = {
            member.name: tar.extractfile(member).read() for member in tar if member.isfile()
        }
    expected = {f"door-v1/{name}": data for name, data in files.items()}
    expected[f"door-v1/{MANIFEST}"] = (store.version_path("door", 1) / MANIFEST).read_bytes()
    assert contents == expected
    mtime = archive.stat().st_mtime_ns
    assert store.archive("door", 1) == archive and archive.stat().st_mtime_ns == mtime
    with pytest.raises(FileNotFoundError):
        store.archive("door", 2)
