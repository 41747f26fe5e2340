"""API fixtures: one app per backend (SQLite file, and a fresh database on the PostgreSQL of
this machine), each with its real embedded worker processes, and one uploaded + indexed
dataset per backend shared by the whole session.

The dataset is what a user would upload: ``lund_door/`` (the 12 photos with the COLMAP model
built from them and its ``database.db``, so there are 3D points to reduce) and
``sacre_coeur/`` (4 photos, downscaled here so indexing stays fast), zipped by the test.
"""

from __future__ import annotations

import io
import os
import time
import uuid
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from PIL import Image
from sqlalchemy import func, select

from app.config import Settings
from app.main import create_app
from app.models import Dataset, Job, Version
from tests.backends import service_absent
from tests.sfm_cache import colmap_model, dataset_images

POSTGRES_ADMIN_URL = "postgresql+psycopg://127.0.0.1:5432/postgres"
SACRE_COEUR_IMAGES = 4
POLL_TIMEOUT_S = 240.0
# Small enough that indexing 16 photos takes seconds; the core's default is 10,000 words.
TEST_VOCAB_SIZE = 256


def _postgres_database() -> Iterator[str]:
    import psycopg

    name = f"slimloc_api_{os.getpid()}_{uuid.uuid4().hex[:8]}"
    try:
        admin = psycopg.connect("host=127.0.0.1 port=5432 dbname=postgres", autocommit=True)
    except psycopg.OperationalError as error:
        service_absent(f"PostgreSQL on 127.0.0.1:5432 is not reachable: {error}")
    with admin:
        admin.execute(f'CREATE DATABASE "{name}"')
    try:
        yield f"postgresql+psycopg://127.0.0.1:5432/{name}"
    finally:
        with psycopg.connect("host=127.0.0.1 port=5432 dbname=postgres", autocommit=True) as admin:
            admin.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def make_settings(data_dir: Path, database_url: str, **overrides: Any) -> Settings:
    values: dict[str, Any] = {
        "data_dir": data_dir,
        "database_url": database_url,
        "queue_url": None,
        "storage_dir": data_dir / "artifacts",
        "workers": 2,
        "max_upload_bytes": 40 * 1024**2,
        "max_archive_members": 200,
        "max_uncompressed_bytes": 64 * 1024**2,
        "max_image_pixels": 30_000_000,
        "heartbeat_interval_s": 0.5,
        "stale_after_s": 15.0,
        "poll_interval_s": 0.2,
        "cancel_grace_s": 5.0,
    }
    values.update(overrides)
    return Settings(**values)


@pytest.fixture(
    scope="session", params=["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)]
)
def backend(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Settings]:
    data_dir = tmp_path_factory.mktemp(f"api-{request.param}")
    if request.param == "sqlite":
        yield make_settings(data_dir, f"sqlite:///{data_dir / 'slimloc.db'}")
        return
    databases = _postgres_database()
    url = next(databases)
    try:
        yield make_settings(data_dir, url)
    finally:
        databases.close()


def new_key(client: TestClient, scope: str, name: str | None = None) -> tuple[str, str]:
    """A new API key of ``scope`` in the app's database: ``(id, key)``."""
    from app.services.keys import create_key

    with client.app.state.session_factory() as session:  # type: ignore[attr-defined]
        row, token = create_key(session=session, scope=scope, name=name or f"test-{scope}")
    return row.id, token


@contextmanager
def admin_client(settings: Settings, **options: Any) -> Iterator[TestClient]:
    """The app with its lifespan run (migrations, embedded worker processes), sending an admin
    key with every request: tests that are not about access control act as the operator."""
    with TestClient(create_app(settings), **options) as test_client:
        test_client.headers["Authorization"] = f"Bearer {new_key(test_client, 'admin')[1]}"
        yield test_client


@pytest.fixture(scope="session")
def client(backend: Settings) -> Iterator[TestClient]:
    with admin_client(backend) as test_client:
        yield test_client


@pytest.fixture()
def settings(client: TestClient) -> Settings:
    return client.app.state.settings  # type: ignore[attr-defined]


def row_counts(client: TestClient) -> dict[str, int]:
    """Rows per table, read straight from the app's database."""
    with client.app.state.session_factory() as session:  # type: ignore[attr-defined]
        return {
            model.__tablename__: int(session.scalar(select(func.count()).select_from(model)) or 0)
            for model in (Dataset, Job, Version)
        }


def storage_entries(settings: Settings) -> dict[str, set[str]]:
    """What is on disk under the dataset and staging folders of the artifact store."""
    root = settings.artifacts_dir.resolve()
    return {
        folder: {p.name for p in (root / folder).iterdir()} if (root / folder).is_dir() else set()
        for folder in ("datasets", ".staging")
    }


def poll(client: TestClient, url: str, *, timeout: float = POLL_TIMEOUT_S) -> dict[str, Any]:
    """GET ``url`` until its ``status`` is final; returns the last body."""
    deadline = time.monotonic() + timeout
    while True:
        response = client.get(url)
        assert response.status_code == 200, response.text
        body = response.json()
        if body["status"] in ("succeeded", "failed", "cancelled"):
            return body
        if time.monotonic() > deadline:
            pytest.fail(f"{url} still {body['status']} after {timeout} s: {body}")
        time.sleep(0.3)


def jpeg(path: Path, max_side: int | None = None) -> bytes:
    if max_side is None:
        return path.read_bytes()
    with Image.open(path) as image:
        image.thumbnail((max_side, max_side))
        out = io.BytesIO()
        image.convert("RGB").save(out, format="JPEG", quality=90)
        return out.getvalue()


@pytest.fixture(scope="session")
def dataset_archive(shared_datasets: Path, test_cache: Path) -> bytes:
    """The zip a user would upload (see the module docstring)."""
    model = colmap_model(shared_datasets, test_cache, "lund_door")
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as archive:
        lund = shared_datasets / "lund_door" / "images"
        for name in dataset_images(shared_datasets, "lund_door"):
            archive.writestr(f"landmarks/lund_door/{name}", jpeg(lund / name))
        sacre = shared_datasets / "sacre_coeur" / "images"
        for name in dataset_images(shared_datasets, "sacre_coeur")[:SACRE_COEUR_IMAGES]:
            archive.writestr(f"landmarks/sacre_coeur/{name}", jpeg(sacre / name, 640))
        for path in sorted(model.iterdir()):
            if path.suffix in (".bin", ".db"):
                archive.write(path, f"landmarks/model/{path.name}", zipfile.ZIP_DEFLATED)
    return out.getvalue()


@pytest.fixture(scope="session")
def uploaded_dataset(client: TestClient, dataset_archive: bytes) -> dict[str, Any]:
    """POST /datasets response (201) for the shared archive."""
    response = client.post(
        "/datasets",
        files={"archive": ("landmarks.zip", dataset_archive, "application/zip")},
        data={"name": "landmarks", "vocab_size": str(TEST_VOCAB_SIZE)},
    )
    assert response.status_code == 201, response.text
    return response.json()


@pytest.fixture(scope="session")
def indexed_dataset(client: TestClient, uploaded_dataset: dict[str, Any]) -> dict[str, Any]:
    body = poll(client, f"/datasets/{uploaded_dataset['id']}")
    assert body["status"] == "succeeded", body
    return body


REDUCTIONS: list[tuple[str, str, dict[str, Any]]] = [
    ("keyframes", "greedy", {"cover_number": 1}),
    ("keyframes", "ilp", {"cover_number": 1}),
    ("keyframes", "exact", {"cover_number": 1}),
    ("points", "greedy", {"min_points": 50}),
    ("points", "ilp", {"min_points": 50, "time_limit": 30}),
    # Keyframes on the model's co-visibility graph (the tf-idf graph is covered by the others).
    ("both", "greedy", {"min_points": 50, "graph": "covisibility", "threshold": 20}),
    ("both", "ilp", {"min_points": 50, "time_limit": 30}),
]


@pytest.fixture(scope="session")
def reductions(
    client: TestClient, indexed_dataset: dict[str, Any]
) -> dict[tuple[str, str], dict[str, Any]]:
    """Every kind x method, queued together into one database, polled to their end."""
    queued = {}
    for kind, method, params in REDUCTIONS:
        response = client.post(
            "/reductions",
            json={
                "dataset_id": indexed_dataset["id"],
                "database": "landmarks",
                "kind": kind,
                "method": method,
                "params": params,
            },
        )
        assert response.status_code == 202, response.text
        queued[(kind, method)] = response.json()
    return {key: poll(client, f"/reductions/{job['id']}") for key, job in queued.items()}
