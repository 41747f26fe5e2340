"""Backends for the worker tests (defined in tests/backends.py, shared with the store and
migration tests)."""

from tests.backends import (  # noqa: F401 -- fixtures
    database_url,
    postgres_database,
    postgres_url,
    redis_namespace,
    session_maker,
    settings,
)
