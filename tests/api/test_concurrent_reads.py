"""Reads never wait for writes: a live `slimloc serve` (embedded, a real worker process) answers
50 concurrent readers while a writer holds a write transaction open the whole time.

Before issue 12 every SQLite transaction, reads included, began with ``BEGIN IMMEDIATE``: each
read queued behind the writer's lock (and behind every other read), so no read finished until
the writer committed. Read sessions now open a deferred transaction, which SQLite's WAL serves
from a snapshot without any lock; PostgreSQL readers never block, and its pool now has a
connection per API thread.
"""

from __future__ import annotations

import http.client
import time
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
    nothing was answered until the pool's 30 s timeout (503), the clients timed out. The read
    cache is off: with it, most requests would never reach a slot."""
    clients = 200
    settings = Settings(
        data_dir=tmp_path / "data", database_url=database_url, read_cache_bytes=0, **FAST
    )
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


def test_a_kept_alive_connection_outlasts_a_slow_client(tmp_path: Path) -> None:
    """A client that takes longer than uvicorn's default 5 s keep-alive to send its next
    request on a connection still gets an answer there. With the default, the server closed
    such connections while clients reused them: 200 readers on 2 cores, each lagging seconds
    behind, counted `RemoteProtocolError` (a disconnect without a response)."""
    from app.cli.service import KEEP_ALIVE_S

    idle_s = 6.0  # beyond uvicorn's default of 5 s, far below KEEP_ALIVE_S
    assert idle_s < KEEP_ALIVE_S
    settings = Settings(
        data_dir=tmp_path / "data", database_url=f"sqlite:///{tmp_path / 'slimloc.db'}", **FAST
    )
    with serve(settings_env(settings), workers=0, log=tmp_path / "serve.log") as (base_url, _):
        connection = http.client.HTTPConnection(base_url.removeprefix("http://"), timeout=10)
        try:
            for attempt in range(2):
                if attempt:
                    time.sleep(idle_s)
                connection.request("GET", "/healthz")
                response = connection.getresponse()
                response.read()
                assert response.status == 200
                # The same socket served both requests (http.client reconnects silently only
                # after a close it has seen; a close it has not seen fails the request).
                assert response.getheader("connection", "keep-alive").lower() != "close"
        finally:
            connection.close()
