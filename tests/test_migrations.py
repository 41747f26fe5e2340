"""Alembic migrations: they build exactly the tables of app.models, on SQLite and PostgreSQL,
idempotently, safely when several processes start at once, and after waiting for a database
server that is not up yet."""

# ruff: noqa: F811 -- pytest fixtures imported from tests.backends are redefined as arguments

from __future__ import annotations

import multiprocessing
import threading
import time

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import inspect
from sqlalchemy.engine import make_url

from app.db import DatabaseUnreachableError, _alembic_config, current_revision, make_engine, migrate
from app.models import Base
from tests.backends import database_url, postgres_database, postgres_url  # noqa: F401
from tests.faults import TcpProxy


def test_migrations_build_the_models_tables(database_url: str) -> None:
    head = ScriptDirectory.from_config(_alembic_config(database_url)).get_current_head()
    assert current_revision(database_url) is None
    migrate(database_url)
    migrate(database_url)  # a second start finds it up to date
    assert current_revision(database_url) == head
    engine = make_engine(database_url)
    try:
        with engine.connect() as connection:
            tables = set(inspect(connection).get_table_names())
            assert {"datasets", "jobs", "databases", "versions", "alembic_version"} <= tables
            # No difference between the migrated schema and the models.
            context = MigrationContext.configure(connection, opts={"compare_type": True})
            assert compare_metadata(context, Base.metadata) == []
    finally:
        engine.dispose()


@pytest.mark.postgres
def test_concurrent_start_ups_migrate_once(postgres_url: str) -> None:
    """Scale-out: the API and workers on several machines start together and migrate once.
    (Embedded, only `slimloc serve` migrates.)"""
    context = multiprocessing.get_context("fork")
    processes = [context.Process(target=migrate, args=(postgres_url,)) for _ in range(3)]
    for process in processes:
        process.start()
    for process in processes:
        process.join(120)
    assert [process.exitcode for process in processes] == [0, 0, 0]
    assert current_revision(postgres_url) is not None


@pytest.mark.postgres
def test_migrate_waits_for_a_database_that_comes_up_later(postgres_url: str) -> None:
    """Start-up order: the API or a worker may start before PostgreSQL accepts connections.
    migrate() keeps trying (bounded backoff) until it does. Before, the first refused
    connection ended the start-up."""
    url = make_url(postgres_url)
    proxy = TcpProxy(url.host or "127.0.0.1", url.port or 5432)  # not up yet: refused
    proxied = url.set(port=proxy.port).render_as_string(hide_password=False)
    opens = threading.Timer(2.0, proxy.up)
    started = time.monotonic()
    opens.start()
    try:
        migrate(proxied, connect_timeout_s=30)
        waited = time.monotonic() - started
        assert current_revision(postgres_url) is not None
        assert 2.0 <= waited < 20, waited
    finally:
        opens.cancel()
        proxy.down()


@pytest.mark.postgres
def test_migrate_gives_up_after_its_timeout_with_a_clear_error(postgres_url: str) -> None:
    url = make_url(postgres_url)
    proxy = TcpProxy(url.host or "127.0.0.1", url.port or 5432)  # never up: always refused
    proxied = url.set(port=proxy.port).render_as_string(hide_password=False)
    started = time.monotonic()
    with pytest.raises(DatabaseUnreachableError, match="DB_CONNECT_TIMEOUT_S") as raised:
        migrate(proxied, connect_timeout_s=1.5)
    assert 1.5 <= time.monotonic() - started < 10
    assert f":{proxy.port}/" in str(raised.value)  # which database, without a password
    assert current_revision(postgres_url) is None
