"""Deleting datasets, versions and databases (rows first, then files), the 409 while a job
reads what is deleted, KEEP_VERSIONS, the bounded archive cache, and a process killed between
the rows and the files followed by the sweep: nothing dangling, nothing else lost."""

# ruff: noqa: F811 -- fixtures imported from tests.api.access are redefined as arguments

from __future__ import annotations

import io
import subprocess
import sys
import tarfile
import textwrap
from pathlib import Path

from sqlalchemy import select

from app.models import Database, Dataset, Job, Version
from app.services.deletion import sweep
from app.store import MANIFEST, content_checksum
from tests.api.access import World, tiny, world  # noqa: F401
from tests.backends import REPO_ROOT, settings_env
from workers.tasks import execute_job


def _versions(w: World, name: str) -> list[int]:
    with w.session() as session:
        return list(
            session.scalars(select(Version.version).where(Version.name == name).order_by("version"))
        )


def _intact(w: World, name: str, version: int) -> bool:
    """The version's files are all there and match its recorded checksum."""
    with w.session() as session:
        row = session.scalar(
            select(Version).where(Version.name == name, Version.version == version)
        )
    path = w.store.version_path(name, version)
    return (
        row is not None
        and (path / MANIFEST).is_file()
        and content_checksum(path)[0] == row.checksum
    )


def test_delete_a_dataset(world: World) -> None:
    dataset_id = world.dataset("write")
    finished = world.job("write", "reduction", dataset_id=dataset_id)
    with world.session() as session:
        session.get(Job, finished).status = "succeeded"  # type: ignore[union-attr]
        session.commit()
    folder = world.store.dataset_dir(dataset_id)
    assert folder.is_dir()
    response = world.client.delete(f"/datasets/{dataset_id}", headers=world.headers("write"))
    assert response.status_code == 204 and response.content == b""
    assert not folder.exists()
    assert (
        world.client.get(f"/datasets/{dataset_id}", headers=world.headers("read")).status_code
        == 404
    )
    assert world.job_row(finished).dataset_id is None  # the job's history stays
    again = world.client.delete(f"/datasets/{dataset_id}", headers=world.headers("write"))
    assert again.status_code == 404 and again.json()["error"]["field"] == "dataset_id"


def test_deleting_a_dataset_a_queued_job_reads_is_409_naming_the_job(world: World) -> None:
    dataset_id = world.dataset("write")
    name, _ = world.publish("write")
    queued = world.client.post(
        "/reductions",
        json={"dataset_id": dataset_id, "database": name, "kind": "keyframes"},
        headers=world.headers("write"),
    ).json()["id"]
    response = world.client.delete(f"/datasets/{dataset_id}", headers=world.headers("admin"))
    assert response.status_code == 409, response.text
    error = response.json()["error"]
    assert (
        error["code"] == "in_use" and queued in error["message"] and error["field"] == "dataset_id"
    )
    assert world.store.dataset_dir(dataset_id).is_dir()
    world.client.post(f"/reductions/{queued}/cancel", headers=world.headers("write"))
    assert (
        world.client.delete(f"/datasets/{dataset_id}", headers=world.headers("write")).status_code
        == 204
    )


def test_delete_a_version_and_localize_falls_back_to_the_newest_left(world: World) -> None:
    name, first = world.publish("write")
    _, second = world.publish("write", name)
    _, third = world.publish("write", name)
    # Caches of the version: an archive and a preview.
    for suffix in ("archive", "preview.png"):
        got = world.client.get(
            f"/databases/{name}/versions/{third}/{suffix}", headers=world.headers("read")
        )
        assert got.status_code == 200
    assert all(path.is_file() for path in world.store.version_caches(name, third))
    response = world.client.delete(
        f"/databases/{name}/versions/{third}", headers=world.headers("write")
    )
    assert response.status_code == 204
    assert _versions(world, name) == [first, second]
    assert not world.store.version_path(name, third).exists()
    assert not any(path.exists() for path in world.store.version_caches(name, third))
    assert _intact(world, name, first) and _intact(world, name, second)
    answer = world.client.post(
        "/localize",
        files={"image": ("q.jpg", world.tiny["photo"].read_bytes(), "image/jpeg")},
        data={"database": name},
        headers=world.headers("read"),
    )
    assert answer.status_code == 200 and answer.json()["version"] == second
    # The next publish takes number 3 again; nothing of the deleted 3 is served for it.
    _, again = world.publish("write", name)
    assert again == third and _intact(world, name, again)


def test_deleting_a_version_an_evaluation_reads_is_409_naming_the_job(world: World) -> None:
    name, version = world.publish("write")
    _, other_version = world.publish("write", name)
    job_id = world.job("other", "evaluation", versions=[{"database": name, "version": version}])
    for url in (f"/databases/{name}/versions/{version}", f"/databases/{name}"):
        response = world.client.delete(url, headers=world.headers("admin"))
        assert response.status_code == 409, response.text
        assert job_id in response.json()["error"]["message"]
    # Another version of the database is not read by the job.
    assert (
        world.client.delete(
            f"/databases/{name}/versions/{other_version}", headers=world.headers("write")
        ).status_code
        == 204
    )
    assert _intact(world, name, version)
    world.client.post(f"/evaluations/{job_id}/cancel", headers=world.headers("other"))
    assert (
        world.client.delete(f"/databases/{name}", headers=world.headers("write")).status_code == 204
    )


def test_delete_a_database_frees_its_name(world: World) -> None:
    name, _ = world.publish("write")
    world.publish("write", name)
    world.client.get(f"/databases/{name}/versions/1/archive", headers=world.headers("read"))
    assert (
        world.client.delete(f"/databases/{name}", headers=world.headers("write")).status_code == 204
    )
    for folder in ("databases", "archives", "previews"):
        assert not (world.store.root / folder / name).exists(), folder
    with world.session() as session:
        assert session.get(Database, name) is None
    assert (
        world.client.get(f"/databases/{name}/versions", headers=world.headers("read")).status_code
        == 404
    )
    # The name is free: the next key to publish into it owns it.
    world.publish("other", name)
    with world.session() as session:
        assert session.get(Database, name).owner_key_id == world.key_ids["other"]  # type: ignore[union-attr]


def _reduce(world: World, who: str, name: str) -> str:
    response = world.client.post(
        "/reductions",
        json={"dataset_id": world.dataset(who), "database": name, "kind": "keyframes"},
        headers=world.headers(who),
    )
    assert response.status_code == 202, response.text
    return response.json()["id"]


def test_keep_versions_prunes_the_oldest_after_each_publish(world: World) -> None:
    settings = world.settings.model_copy(update={"keep_versions": 2})
    name = world.unique("kept")
    reader = None
    for round_ in range(4):
        job_id = _reduce(world, "write", name)
        assert execute_job(job_id, settings=settings) == "succeeded", world.job_row(job_id).error
        if round_ == 1:
            # Version 1 is read by a queued evaluation: it survives the pruning meanwhile.
            reader = world.job("write", "evaluation", versions=[{"database": name, "version": 1}])
    assert _versions(world, name) == [1, 3, 4]
    assert not world.store.version_path(name, 2).exists()
    assert all(_intact(world, name, v) for v in (1, 3, 4))
    world.client.post(f"/evaluations/{reader}/cancel", headers=world.headers("write"))
    job_id = _reduce(world, "write", name)
    assert execute_job(job_id, settings=settings) == "succeeded"
    assert _versions(world, name) == [4, 5]
    assert not world.store.version_path(name, 1).exists()


def test_a_worker_does_not_publish_into_a_database_another_key_took_meanwhile(world: World) -> None:
    name = world.unique("race")
    job_id = _reduce(world, "other", name)  # a new name: allowed at request time
    world.publish("write", name)  # ... but "write" publishes into it first
    assert execute_job(job_id, settings=world.settings) == "failed"
    error = world.job_row(job_id).error
    assert error["code"] == "forbidden" and name in error["message"]  # type: ignore[index]
    assert _versions(world, name) == [1]


def _archive_files(body: bytes) -> dict[str, bytes]:
    with tarfile.open(fileobj=io.BytesIO(body)) as tar:
        return {m.name.split("/", 1)[1]: tar.extractfile(m).read() for m in tar if m.isfile()}  # type: ignore[union-attr]


def test_the_archive_cache_stays_within_archive_cache_bytes(world: World) -> None:
    name, _ = world.publish("write")
    for _ in range(3):
        world.publish("write", name)
    expected = {
        path.relative_to(world.store.version_path(name, 1)).as_posix(): path.read_bytes()
        for path in world.store.version_path(name, 1).rglob("*")
        if path.is_file()
    }
    first = world.client.get(f"/databases/{name}/versions/1/archive", headers=world.headers("read"))
    size = len(first.content)
    assert int(first.headers["Content-Length"]) == size
    assert _archive_files(first.content) == expected
    app_settings = world.client.app.state.settings  # type: ignore[attr-defined]
    original = app_settings.archive_cache_bytes
    try:
        for limit, cached in ((int(size * 2.5), 2), (0, 0)):
            app_settings.archive_cache_bytes = limit
            for version in (1, 2, 3, 4):
                got = world.client.get(
                    f"/databases/{name}/versions/{version}/archive", headers=world.headers("read")
                )
                assert got.status_code == 200
                assert MANIFEST in _archive_files(got.content)
            archives = list((world.store.root / "archives").glob("*/*.tar.gz"))
            assert sum(path.stat().st_size for path in archives) <= limit
            assert len([p for p in archives if p.parent.name == name]) == cached
        # Least recently used out: with room for two, the two last downloads stay.
        app_settings.archive_cache_bytes = int(size * 2.5)
        for version in (1, 2, 3):
            world.client.get(
                f"/databases/{name}/versions/{version}/archive", headers=world.headers("read")
            )
        assert sorted(p.name for p in (world.store.root / "archives" / name).iterdir()) == [
            "2.tar.gz",
            "3.tar.gz",
        ]
    finally:
        app_settings.archive_cache_bytes = original


# ----------------------------------------------------------------------------- a crash


_KILLED_BETWEEN_ROWS_AND_FILES = """
import os, sys
from app.config import get_settings
from app.db import get_engine, session_factory
from app.services import deletion
from app.services.keys import ANONYMOUS_ADMIN
from app.store import ArtifactStore

def die(*args, **kwargs):
    os._exit(17)  # the process dies after the rows committed, before a file is removed

for method in ("remove_version", "remove_database", "remove_dataset"):
    setattr(ArtifactStore, method, die)
settings = get_settings()
store = ArtifactStore(settings.artifacts_dir)
with session_factory(get_engine(settings.database_url))() as session:
    what, *args = sys.argv[1:]
    if what == "version":
        deletion.delete_version(session=session, store=store, name=args[0], version=int(args[1]),
                                caller=ANONYMOUS_ADMIN)
    elif what == "database":
        deletion.delete_database(session=session, store=store, name=args[0], caller=ANONYMOUS_ADMIN)
    else:
        deletion.delete_dataset(session=session, store=store, dataset_id=args[0],
                                caller=ANONYMOUS_ADMIN)
"""


def _killed_deletion(world: World, *args: str) -> None:
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(_KILLED_BETWEEN_ROWS_AND_FILES), *args],
        cwd=REPO_ROOT,
        env=settings_env(world.settings),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 17, done.stderr


def test_a_deletion_killed_between_rows_and_files_leaves_garbage_the_sweep_removes(
    world: World,
) -> None:
    keep_name, keep_version = world.publish("write")
    name, doomed = world.publish("write")
    _, kept_sibling = world.publish("write", name)
    gone_name, _ = world.publish("write")
    world.client.get(f"/databases/{name}/versions/{doomed}/archive", headers=world.headers("read"))
    dataset_id = world.dataset("write")
    kept_dataset = world.dataset("write")

    _killed_deletion(world, "version", name, str(doomed))
    _killed_deletion(world, "database", gone_name)
    _killed_deletion(world, "dataset", dataset_id)

    # The rows are gone, the files are still there: garbage, never a row without files.
    assert _versions(world, name) == [kept_sibling] and _versions(world, gone_name) == []
    with world.session() as session:
        assert session.get(Dataset, dataset_id) is None
        assert session.get(Database, gone_name) is None
        for row in session.scalars(select(Version)):
            assert Path(row.path).is_dir(), f"{row.name} v{row.version} lost its files"
    assert world.store.version_path(name, doomed).is_dir()
    assert world.store.archive_path(name, doomed).is_file()
    assert world.store.dataset_dir(dataset_id).is_dir()

    # Young garbage is left alone (an upload or publish may be about to commit it) ...
    with world.session() as session:
        assert sweep(session=session, store=world.store, grace_s=3600) == []
    # ... and the sweep after the grace removes exactly the garbage.
    with world.session() as session:
        removed = sweep(session=session, store=world.store, grace_s=0)
    assert f"databases/{name}/{doomed}" in removed
    assert f"archives/{name}/{doomed}.tar.gz" in removed
    assert f"databases/{gone_name}" in removed
    assert f"datasets/{dataset_id}" in removed
    assert not world.store.version_path(name, doomed).exists()
    assert not world.store.database_dir(gone_name).exists()
    assert not world.store.dataset_dir(dataset_id).exists()
    # Nothing that was not asked to be deleted is lost.
    assert _intact(world, name, kept_sibling) and _intact(world, keep_name, keep_version)
    assert world.store.dataset_dir(kept_dataset).is_dir()
    with world.session() as session:
        versions = session.execute(select(Version.name, Version.version)).all()
        folders = session.scalars(select(Dataset.storage_path)).all()
    assert versions and all(_intact(world, name, number) for name, number in versions)
    assert folders and all(Path(folder).is_dir() for folder in folders)
    with world.session() as session:  # a second sweep finds nothing left to do
        assert sweep(session=session, store=world.store, grace_s=0) == []


def test_the_sweep_leaves_staging_named_after_a_process_to_recovery(world: World) -> None:
    """A staging folder named after its process (pid@host~...) may hold an hours-long job's
    work: only recovery, which knows whether that process lives, removes it (issue 12). A
    folder of another name is garbage once past the grace."""
    in_use = world.store.staging_dir()  # this process's: alive
    other_host = world.store.staging_root / "4242@another-host~job"
    other_host.mkdir()
    stray = world.store.staging_root / "abandoned"
    stray.mkdir()
    with world.session() as session:
        removed = sweep(session=session, store=world.store, grace_s=0)
    assert removed == [".staging/abandoned"]
    assert in_use.is_dir() and other_host.is_dir() and not stray.exists()
    in_use.rmdir()
    other_host.rmdir()
