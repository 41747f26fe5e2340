"""A small service world for the access-control, deletion and quota tests.

An app without worker processes (its jobs stay queued, so cancelling and "a job still reads it"
are deterministic), on SQLite or PostgreSQL, with one key per scope and a real localization
database (three renderings of the synthetic box scene, indexed in a few seconds) that tests
publish as versions owned by whichever key they like.
"""

from __future__ import annotations

import io
import shutil
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.jobs import create_job
from app.main import create_app
from app.models import Dataset, Job, new_id, utcnow
from app.store import ArtifactStore
from tests.api.conftest import _postgres_database, make_settings, new_key

SCOPED = ("read", "write", "other", "admin")  # "other": a second write key


def build_tiny_database(root: Path) -> dict[str, Path]:
    """Three box renderings (the photos) and the database indexed from them."""
    from app.core.database import IndexConfig, build_database
    from tests.synthetic_scenes import box_scene, orbit_views, write_views

    faces = box_scene(0)
    photos = write_views(faces, orbit_views(3, spread_deg=40), root / "box", suffix=".jpg")
    database = build_database(
        [root / "box"],
        root / "database",
        config=IndexConfig(vocab_size=64, max_size=320, max_features=300),
    )
    return {"database": database, "photo": photos[0], "photos_dir": root / "box"}


def photos_zip(folder: Path, place: str = "box") -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as archive:
        for path in sorted(folder.iterdir()):
            archive.writestr(f"{place}/{path.name}", path.read_bytes())
    return out.getvalue()


@dataclass
class World:
    client: TestClient
    settings: Settings
    tiny: dict[str, Path]
    keys: dict[str, str] = field(default_factory=dict)  # principal -> token
    key_ids: dict[str, str] = field(default_factory=dict)
    counter: int = 0

    @property
    def store(self) -> ArtifactStore:
        return self.client.app.state.store  # type: ignore[attr-defined]

    def session(self):  # type: ignore[no-untyped-def]
        return self.client.app.state.session_factory()  # type: ignore[attr-defined]

    def headers(self, principal: str) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.keys[principal]}"} if principal in self.keys else {}

    def unique(self, prefix: str) -> str:
        self.counter += 1
        return f"{prefix}{self.counter}"

    def publish(self, owner: str, name: str | None = None) -> tuple[str, int]:
        """Publish the tiny database as a new version owned by ``owner``'s key."""
        name = name or self.unique("db")
        staging = self.store.staging_dir()
        shutil.copytree(self.tiny["database"], staging, dirs_exist_ok=True)
        with self.session() as session:
            row = self.store.publish_version(
                session=session,
                name=name,
                staging=staging,
                manifest={"kind": "keyframes", "method": "greedy", "statistics": {}},
                owner_key_id=self.key_ids.get(owner),
            )
        return row.name, row.version

    def dataset(self, owner: str, status: str = "succeeded") -> str:
        """An indexed-looking dataset row owned by ``owner``, with a folder on disk."""
        dataset_id = new_id()
        folder = self.store.dataset_dir(dataset_id)
        folder.mkdir(parents=True)
        (folder / "upload.txt").write_text("photos")
        with self.session() as session:
            session.add(
                Dataset(
                    id=dataset_id,
                    name="tiny",
                    status=status,
                    storage_path=str(folder),
                    database_path=str(self.tiny["database"]),
                    images=3,
                    places=[{"name": "box", "images": 3}],
                    points=100,
                    errors=[],
                    info={"archive_bytes": 1000},
                    owner_key_id=self.key_ids.get(owner),
                    created_at=utcnow(),
                )
            )
            session.commit()
        return dataset_id

    def job(self, owner: str, kind: str, **params: Any) -> str:
        """A queued job owned by ``owner`` (no worker runs it)."""
        with self.session() as session:
            job = create_job(
                session=session,
                kind=kind,
                params=params,
                dataset_id=params.pop("dataset_id", None),
                settings=self.settings,
                owner_key_id=self.key_ids.get(owner),
                enqueue=False,
            )
            session.commit()
            return job.id

    def job_row(self, job_id: str) -> Job:
        with self.session() as session:
            job = session.get(Job, job_id)
            assert job is not None
            return job


@contextmanager
def make_world(data_dir: Path, database_url: str, tiny: dict[str, Path], **overrides: Any):  # type: ignore[no-untyped-def]
    settings = make_settings(data_dir, database_url, workers=0, **overrides)
    with TestClient(create_app(settings)) as client:
        world = World(client=client, settings=settings, tiny=tiny)
        for principal in SCOPED:
            scope = "write" if principal == "other" else principal
            world.key_ids[principal], world.keys[principal] = new_key(client, scope, principal)
        revoked_id, world.keys["revoked"] = new_key(client, "admin", "revoked")
        from app.services.keys import revoke_key

        with world.session() as session:
            revoke_key(session=session, key_id=revoked_id)
        world.keys["bad"] = "slk_" + "A" * 43
        yield world


@pytest.fixture(scope="session")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return build_tiny_database(tmp_path_factory.mktemp("tiny"))


@pytest.fixture(
    scope="module", params=["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)]
)
def world(
    request: pytest.FixtureRequest,
    tmp_path_factory: pytest.TempPathFactory,
    tiny: dict[str, Path],
) -> Iterator[World]:
    """The world on the embedded default (SQLite) and on PostgreSQL; module settings may be
    overridden by a module-level ``WORLD_SETTINGS`` dict."""
    overrides = getattr(request.module, "WORLD_SETTINGS", {})
    data_dir = tmp_path_factory.mktemp(f"world-{request.param}")
    if request.param == "sqlite":
        with make_world(data_dir, f"sqlite:///{data_dir / 'slimloc.db'}", tiny, **overrides) as w:
            yield w
        return
    databases = _postgres_database()
    url = next(databases)
    try:
        with make_world(data_dir, url, tiny, **overrides) as w:
            yield w
    finally:
        databases.close()
