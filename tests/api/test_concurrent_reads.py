"""Reads never wait for writes: a live `slimloc serve` (embedded, a real worker process) answers
50 concurrent readers while a writer holds a write transaction open the whole time.

Before issue 12 every SQLite transaction, reads included, began with ``BEGIN IMMEDIATE``: each
read queued behind the writer's lock (and behind every other read), so no read finished until
the writer committed. Read sessions now open a deferred transaction, which SQLite's WAL serves
from a snapshot without any lock; PostgreSQL readers never block, and its pool now has a
connection per API thread.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from app.config import Settings
from bench.load import HeldWriter, key_headers, read_calls, run_load, seed_rows, serve
from tests.backends import (  # noqa: F401 -- fixtures
    FAST,
    database_url,
    postgres_database,
    postgres_url,
    settings_env,
)

pytestmark = pytest.mark.slow

CLIENTS = 50
LOAD_S = 4.0
# The writer holds its transaction longer than the load lasts, so a read that waits for it
# cannot finish within LOAD_S.
HOLD_S = 12.0


def test_reads_do_not_wait_for_a_held_write(
    database_url: str,  # noqa: F811 -- the fixture
    tmp_path: Path,
) -> None:
    settings = Settings(data_dir=tmp_path / "data", database_url=database_url, **FAST)
    rows = seed_rows(settings.database_url)
    env = settings_env(settings)
    with serve(env, workers=1, log=tmp_path / "serve.log") as (base_url, process):
        writer = HeldWriter(settings.database_url, rows.running_id, hold_s=HOLD_S, every_s=0.1)
        writer.start()
        try:
            assert writer.holding.wait(10), writer.errors
            result = run_load(
                base_url,
                read_calls(rows.reduction_id),
                clients=CLIENTS,
                duration_s=LOAD_S,
                max_requests=20_000,
                request_timeout_s=HOLD_S + 10,
                server_pid=process.pid,
                headers=key_headers(rows),
            )
            still_holding = writer.holding.is_set()
        finally:
            writer.stop()
    assert not result.errors, (result.errors, (tmp_path / "serve.log").read_text()[-3000:])
    assert not writer.errors
    # Every read finished while the write was still open (none waited HOLD_S for its lock).
    assert result.requests >= CLIENTS * 2, result.requests
    assert max(result.latencies_s) < LOAD_S + 1.0, max(result.latencies_s)
    assert still_holding, "the writer committed before the load ended: the test proves nothing"


def test_more_readers_than_threads_never_wait_for_a_connection(
    database_url: str,  # noqa: F811 -- the fixture
    tmp_path: Path,
) -> None:
    """200 concurrent readers, 5x the API's 40 threads. Before the database slots
    (app.api.deps.hold_database_slot), every pooled connection ended up held by a request
    waiting for a thread to build its response while every thread waited for a connection:
    nothing was answered until the pool's 30 s timeout (503), the clients timed out."""
    clients = 200
    settings = Settings(data_dir=tmp_path / "data", database_url=database_url, **FAST)
    rows = seed_rows(settings.database_url)
    log = tmp_path / "serve.log"
    with serve(settings_env(settings), workers=0, log=log) as (base_url, process):
        result = run_load(
            base_url,
            read_calls(rows.reduction_id),
            clients=clients,
            duration_s=LOAD_S,
            max_requests=20_000,
            request_timeout_s=25,
            server_pid=process.pid,
            headers=key_headers(rows),
        )
    assert not result.errors, (result.errors, log.read_text()[-3000:])
    assert result.requests >= clients, result.requests
