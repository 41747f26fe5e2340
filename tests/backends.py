"""Real backends for the service tests: SQLite files, fresh PostgreSQL databases, Redis.

``database_url`` is parametrized over SQLite and PostgreSQL; a test run creates one PostgreSQL
database (dropped afterwards) and every test its own schema in it, and every Redis test its own
key namespace, so runs and tests never see each other's rows or messages. Test modules import
the fixtures they use from here.
"""

from __future__ import annotations

import json
import os
import socket
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

from app.config import Settings
from app.db import get_engine, migrate, session_factory

REPO_ROOT = Path(__file__).resolve().parents[1]
PG_HOST, PG_PORT = "127.0.0.1", 5432
REDIS_URL = "redis://127.0.0.1:6379/0"

# Fast timings so heartbeat, staleness and redelivery happen within a few seconds.
FAST = {
    "heartbeat_interval_s": 0.3,
    "stale_after_s": 3.0,
    "poll_interval_s": 0.2,
    "cancel_grace_s": 1.0,
    "queue_heartbeat_timeout_s": 3.0,
    "queue_maintenance_chance": 200_000,
    "job_handler_modules": ["tests.workers.handlers"],
}


def service_absent(message: str) -> None:
    """Skip a test whose server is absent from a developer's machine; fail it in CI.

    ``.ci/run`` starts PostgreSQL and Redis, so there a missing server is a broken set-up, and
    skipping would let the database and queue tests pass without running.
    """
    if os.environ.get("CI"):
        pytest.fail(f"{message} (CI starts it in .ci/run)")
    pytest.skip(message)


def _reachable(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=1):
            return True
    except OSError:
        return False


def _pg_admin_url() -> str:
    import psycopg

    for user in ("root", "postgres"):
        url = f"postgresql://{user}@{PG_HOST}:{PG_PORT}/test"
        try:
            with psycopg.connect(url, connect_timeout=2):
                return url
        except psycopg.OperationalError:
            continue
    service_absent("no PostgreSQL role root or postgres with trust auth on 127.0.0.1:5432")


@pytest.fixture(scope="session")
def postgres_database() -> Iterator[tuple[str, str]]:
    """A PostgreSQL database for this test run: ``(admin url, database name)``."""
    if not _reachable(PG_HOST, PG_PORT):
        service_absent("PostgreSQL is not running on 127.0.0.1:5432")
    import psycopg

    admin = _pg_admin_url()
    name = f"slimloc_test_{uuid.uuid4().hex[:12]}"
    with psycopg.connect(admin, autocommit=True) as connection:
        connection.execute(f'CREATE DATABASE "{name}" TEMPLATE template0')
    try:
        yield admin, name
    finally:
        with psycopg.connect(admin, autocommit=True) as connection:
            connection.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


@pytest.fixture
def postgres_url(postgres_database: tuple[str, str]) -> Iterator[str]:
    """A fresh schema (the search_path of every connection) for one test."""
    import psycopg

    admin, name = postgres_database
    schema = f"t_{uuid.uuid4().hex[:12]}"
    database_admin = admin.rsplit("/", 1)[0] + f"/{name}"
    with psycopg.connect(database_admin, autocommit=True) as connection:
        connection.execute(f'CREATE SCHEMA "{schema}"')
    user = admin.split("//")[1].split("@")[0]
    url = f"postgresql+psycopg://{user}@{PG_HOST}:{PG_PORT}/{name}?options=-csearch_path%3D{schema}"
    try:
        yield url
    finally:
        get_engine(url).dispose()
        with psycopg.connect(database_admin, autocommit=True) as connection:
            connection.execute(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE')


@pytest.fixture(params=["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)])
def database_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'slimloc.db'}"
    return request.getfixturevalue("postgres_url")


@pytest.fixture
def settings(database_url: str, tmp_path: Path) -> Settings:
    """Embedded-mode settings on a migrated database of the parametrized backend."""
    result = Settings(data_dir=tmp_path, database_url=database_url, workers=2, **FAST)
    migrate(result.database_url)
    return result


@pytest.fixture
def redis_namespace() -> Iterator[str]:
    if not _reachable("127.0.0.1", 6379):
        service_absent("Redis is not running on 127.0.0.1:6379")
    import redis

    namespace = f"slimloc-test-{uuid.uuid4().hex[:12]}"
    yield namespace
    client = redis.Redis.from_url(REDIS_URL)
    keys = list(client.scan_iter(match=f"{namespace}*", count=1000))
    if keys:
        client.delete(*keys)
    client.close()


@pytest.fixture
def session_maker(settings: Settings):  # type: ignore[no-untyped-def]
    return session_factory(get_engine(settings.database_url))


def settings_env(settings: Settings) -> dict[str, str]:
    """The environment that makes a `slimloc` subprocess read exactly ``settings``."""
    env = dict(os.environ)
    for name, value in settings.model_dump().items():
        if value is None:
            env.pop(name.upper(), None)
        elif isinstance(value, list | dict):
            env[name.upper()] = json.dumps(value)
        else:
            env[name.upper()] = str(value)
    env["PYTHONPATH"] = str(REPO_ROOT)
    return env
