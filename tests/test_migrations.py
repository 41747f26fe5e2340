"""Alembic migrations: they build exactly the tables of app.models, on SQLite and PostgreSQL,
idempotently, and safely when several processes start at once."""

# ruff: noqa: F811 -- pytest fixtures imported from tests.backends are redefined as arguments

from __future__ import annotations

import multiprocessing

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import inspect

from app.db import _alembic_config, current_revision, make_engine, migrate
from app.models import Base
from tests.backends import database_url, postgres_database, postgres_url  # noqa: F401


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
