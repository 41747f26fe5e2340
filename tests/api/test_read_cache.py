"""The read cache (app/api/read_cache.py): an answer from memory is the endpoint's own answer at
the same database state, and any commit, by this process or another, is seen by the next read.

Run on a real SQLite file and a real PostgreSQL schema; the writes come through the app's own
service functions, a connection of another engine, and another process (as a worker's are).
"""

from __future__ import annotations

import subprocess
import sys
import threading
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import anyio
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import event, text, update

from app.api.read_cache import CACHED_OPERATIONS, CachedAnswer, ReadCacheMiddleware, ResponseCache
from app.db import ChangeProbe, make_engine, migrate, session_factory
from app.main import create_app
from app.models import Job
from app.services.keys import revoke_key
from bench.load import key_headers, seed_rows
from tests.api.conftest import make_settings
from tests.backends import (  # noqa: F401 -- fixtures
    database_url,
    postgres_database,
    postgres_url,
)

REPO_ROOT = Path(__file__).resolve().parents[2]


def _answer(body: bytes) -> CachedAnswer:
    return CachedAnswer(headers=((b"content-type", b"application/json"),), body=body, route=None)


def test_the_cache_holds_one_state_and_its_byte_bound() -> None:
    cache = ResponseCache(max_bytes=160)  # entries of at most 10 bytes
    cache.observe("s1")
    cache.put("s1", "a", _answer(b"a" * 10))
    cache.put("s1", "too big", _answer(b"b" * 11))
    cache.put("s0", "old", _answer(b"c"))  # built at another state: not kept
    assert cache.get("s1", "a") is not None
    assert cache.get("s1", "too big") is None
    assert cache.get("s1", "old") is None
    assert cache.get("s2", "a") is None  # asked at another state
    for number in range(20):
        cache.put("s1", number, _answer(b"x" * 10))
    assert len(cache) == 16  # 160 bytes: the least recently used went first
    assert cache.get("s1", "a") is None and cache.get("s1", 19) is not None
    cache.observe("s2")
    assert len(cache) == 0 and cache.get("s2", 19) is None


def _probe_engine(url: str) -> Any:
    migrate(url)
    return make_engine(url, pool_size=1)


def test_the_probe_token_changes_with_every_commit_and_only_then(
    database_url: str,  # noqa: F811 -- the fixture
) -> None:
    engine = _probe_engine(database_url)
    probe = ChangeProbe(database_url)
    try:
        first = probe.token()
        assert first is not None
        assert probe.token() == first  # nothing committed
        with engine.connect() as connection:
            connection.execute(text("SELECT count(*) FROM jobs")).scalar()
            connection.commit()
        assert probe.token() == first  # a read is not a change
        tokens = [first]
        for number in range(3):
            with session_factory(engine)() as session:
                session.execute(text("UPDATE jobs SET progress = :p"), {"p": number / 10})
                session.execute(
                    text(
                        "INSERT INTO databases (name, created_at) VALUES (:name, CURRENT_TIMESTAMP)"
                    ),
                    {"name": f"probe-{number}"},
                )
                session.commit()
            tokens.append(probe.token())
        assert len(set(tokens)) == len(tokens), tokens
        # A commit from another process, as a worker's.
        script = (
            "import sys; from sqlalchemy import text; from app.db import make_engine\n"
            "engine = make_engine(sys.argv[1])\n"
            'with engine.begin() as c: c.execute(text("DELETE FROM databases"))\n'
        )
        subprocess.run(
            [sys.executable, "-c", script, database_url], cwd=REPO_ROOT, check=True, timeout=60
        )
        assert probe.token() not in tokens
    finally:
        probe.close()
        engine.dispose()


def test_the_probe_reconnects_after_a_lost_connection(
    postgres_url: str,  # noqa: F811 -- the fixture
) -> None:
    """A probe whose connection was killed has no token for that call (the cache is bypassed),
    then reconnects; its tokens are of a new generation, never equal to one from before."""
    import psycopg

    engine = _probe_engine(postgres_url)
    probe = ChangeProbe(postgres_url)
    try:
        before = probe.token()
        backend_pid = probe._connection.driver_connection.info.backend_pid
        admin = postgres_url.replace("postgresql+psycopg", "postgresql").split("?")[0]
        with psycopg.connect(admin, autocommit=True) as connection:
            connection.execute("SELECT pg_terminate_backend(%s)", (backend_pid,))
        after = [probe.token() for _ in range(2)]
        assert after[-1] is not None
        assert before not in after
    finally:
        probe.close()
        engine.dispose()


@pytest.fixture()
def seeded(database_url: str) -> Iterator[tuple[str, Any]]:  # noqa: F811
    rows = seed_rows(database_url, datasets=3, jobs=6, versions=3)
    yield database_url, rows


def _app(tmp_path: Path, url: str, **overrides: Any) -> TestClient:
    settings = make_settings(tmp_path / "data", url, workers=0, **overrides)
    return TestClient(create_app(settings))


def _read_paths(rows: Any) -> dict[str, str]:
    """A path of every cached operation (and the operation it is)."""
    return {
        "list_datasets": "/datasets?limit=2",
        "get_dataset": f"/datasets/{rows.dataset_id}",
        "list_reductions": "/reductions",
        "get_reduction": f"/reductions/{rows.reduction_id}",
        "list_evaluations": "/evaluations",
        "get_evaluation": "/evaluations/00000000-0000-0000-0000-000000000000",
        "list_databases": "/databases",
        "list_versions": "/databases/load/versions",
        "get_version": "/databases/load/versions/2",
    }


def test_every_cached_operation_is_listed_and_answers_as_without_the_cache(
    seeded: tuple[str, Any], tmp_path: Path
) -> None:
    url, rows = seeded
    paths = _read_paths(rows)
    assert set(paths) == CACHED_OPERATIONS
    headers = key_headers(rows)
    with (
        _app(tmp_path / "cached", url) as cached,
        _app(tmp_path / "plain", url, read_cache_bytes=0) as plain,
    ):
        for operation, path in paths.items():
            expected = plain.get(path, headers=headers)
            for _ in range(2):  # the miss that fills the cache, then the hit
                got = cached.get(path, headers=headers)
                assert got.status_code == expected.status_code, (operation, got.text)
                assert got.content == expected.content, operation
                assert got.headers["content-type"] == expected.headers["content-type"]
                assert got.headers["x-request-id"] != expected.headers["x-request-id"]


def test_a_hit_runs_no_statement_of_the_app_and_a_commit_is_seen_at_once(
    seeded: tuple[str, Any], tmp_path: Path
) -> None:
    url, rows = seeded
    headers = key_headers(rows)
    path = f"/reductions/{rows.reduction_id}"
    with _app(tmp_path, url) as client:
        statements: Counter[str] = Counter()

        def count(*_args: Any) -> None:
            statements["app"] += 1

        engine = client.app.state.engine  # type: ignore[attr-defined]
        event.listen(engine, "before_cursor_execute", count)
        assert client.get(path, headers=headers).json()["status"] == "succeeded"
        built = statements["app"]
        assert built >= 2  # the key lookup and the job
        assert client.get(path, headers=headers).json()["status"] == "succeeded"
        assert statements["app"] == built  # from memory

        # A worker's write, from another engine (another connection pool, as another process).
        other = make_engine(url, pool_size=1)
        with session_factory(other)() as session:
            session.execute(update(Job).where(Job.id == rows.reduction_id).values(stage="moved"))
            session.commit()
        other.dispose()
        assert client.get(path, headers=headers).json()["stage"] == "moved"
        assert statements["app"] > built

        # A key revoked in the app's own pool: its very next request is refused.
        with client.app.state.session_factory() as session:  # type: ignore[attr-defined]
            from app.models import ApiKey

            key_id = session.query(ApiKey.id).filter(ApiKey.name == "bench-load").scalar()
            revoke_key(session=session, key_id=key_id)
        assert client.get(path, headers=headers).status_code == 401
        event.remove(engine, "before_cursor_execute", count)


class _Endpoint:
    """An ASGI app standing for a cached endpoint: counts its calls and answers once
    ``release`` is set, so concurrent misses are in flight together."""

    def __init__(self, status: int) -> None:
        self.status = status
        self.calls = 0
        self.release = anyio.Event()
        self.route = type("Route", (), {"name": "list_databases", "path": "/databases"})()

    async def __call__(self, scope: Any, _receive: Any, send: Any) -> None:
        self.calls += 1
        await self.release.wait()
        scope["route"] = self.route
        await send(
            {
                "type": "http.response.start",
                "status": self.status,
                "headers": [(b"content-type", b"application/json")],
            }
        )
        await send({"type": "http.response.body", "body": b'{"n": %d}' % self.calls})


def _concurrent_gets(middleware: ReadCacheMiddleware, endpoint: _Endpoint, count: int) -> list:
    answers: list[tuple[int, bytes]] = []

    async def one() -> None:
        sent: list[dict] = []

        async def send(message: dict) -> None:
            sent.append(message)

        async def receive() -> dict:
            return {"type": "http.request", "body": b""}

        scope = {"type": "http", "method": "GET", "path": "/databases", "headers": []}
        await middleware(scope, receive, send)
        answers.append((sent[0]["status"], sent[1]["body"]))

    async def main() -> None:
        async with anyio.create_task_group() as group:
            for _ in range(count):
                group.start_soon(one)
            while endpoint.calls == 0:
                await anyio.sleep(0.01)
            await anyio.sleep(0.2)  # every request is past the probe, waiting
            endpoint.release.set()

    anyio.run(main)
    return answers


def test_concurrent_misses_of_one_key_build_one_answer(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'slimloc.db'}"
    engine = _probe_engine(url)
    probe = ChangeProbe(url)  # a real probe on a database nobody writes: one state throughout
    try:
        endpoint = _Endpoint(200)
        middleware = ReadCacheMiddleware(endpoint, cache=ResponseCache(1 << 20), probe=probe)
        answers = _concurrent_gets(middleware, endpoint, 20)
        assert endpoint.calls == 1
        assert answers == [(200, b'{"n": 1}')] * 20

        failing = _Endpoint(500)
        middleware = ReadCacheMiddleware(failing, cache=ResponseCache(1 << 20), probe=probe)
        answers = _concurrent_gets(middleware, failing, 5)
        # The first answer was not a 200: every waiting request built its own.
        assert failing.calls == 5
        assert sorted(status for status, _ in answers) == [500] * 5
    finally:
        probe.close()
        engine.dispose()


def test_without_a_token_every_request_goes_to_the_endpoint() -> None:
    """An in-memory SQLite database cannot be probed (each connection has its own): no token,
    so nothing is kept and each request is the endpoint's."""
    probe = ChangeProbe("sqlite://")
    assert probe.token() is None
    endpoint = _Endpoint(200)
    endpoint.release.set()
    middleware = ReadCacheMiddleware(endpoint, cache=ResponseCache(1 << 20), probe=probe)
    for number in range(1, 4):
        assert _concurrent_gets(middleware, endpoint, 1) == [(200, b'{"n": %d}' % number)]
    assert endpoint.calls == 3
    probe.close()


def test_concurrent_readers_and_a_writer_never_read_an_older_state(
    seeded: tuple[str, Any], tmp_path: Path
) -> None:
    """While a writer commits version after version, a reader that saw the writer's commit N
    finish before it sent its request always reads at least N."""
    url, rows = seeded
    headers = key_headers(rows)
    path = f"/reductions/{rows.reduction_id}"
    stop = threading.Event()
    committed = [0]
    errors: list[str] = []

    def write() -> None:
        engine = make_engine(url, pool_size=1)
        try:
            for number in range(1, 10_000):
                if stop.is_set():
                    return
                with session_factory(engine)() as session:
                    session.execute(
                        update(Job).where(Job.id == rows.reduction_id).values(stage=f"s{number}")
                    )
                    session.commit()
                committed[0] = number
        finally:
            engine.dispose()

    with _app(tmp_path, url) as client:
        writer = threading.Thread(target=write, daemon=True)
        writer.start()
        try:
            for _ in range(300):
                floor = committed[0]
                stage = client.get(path, headers=headers).json()["stage"]
                seen = int(stage[1:]) if stage.startswith("s") else 0
                if seen < floor:
                    errors.append(f"read s{seen} after s{floor} was committed")
        finally:
            stop.set()
            writer.join(30)
    assert committed[0] > 10, committed
    assert not errors, errors[:5]


def test_a_database_that_cannot_be_probed_turns_the_probe_off(
    postgres_url: str,  # noqa: F811 -- the fixture
) -> None:
    """PostgreSQL before 13 has no pg_current_snapshot(): the refused query turns the probe off
    for good (one warning), instead of a failed query and a reconnect on every request."""
    engine = _probe_engine(postgres_url)
    probe = ChangeProbe(postgres_url)
    probe._query = "SELECT pg_no_such_function()"  # what such a server answers to ours
    try:
        assert probe.token() is None
        assert probe._engine is None
        probe._query = "SELECT 1"
        assert probe.token() is None  # off for good
    finally:
        probe.close()
        engine.dispose()
