"""Request dependencies as ``Annotated`` aliases; the objects live on ``app.state``
(set by :func:`app.main.create_app`), so two apps with different settings (tests: SQLite and
PostgreSQL) can run in one process."""

from __future__ import annotations

from collections.abc import AsyncIterator, Iterator
from typing import Annotated

import anyio
import anyio.to_thread
from fastapi import Depends, Request
from sqlalchemy.orm import Session

from app.config import Settings
from app.services.localization import LocalizerCache
from app.store import ArtifactStore

# Dependencies that only read app.state are coroutines: FastAPI runs a plain function
# dependency in its thread pool, a thread hand-off per dependency per request for nothing.


async def get_app_settings(request: Request) -> Settings:
    return request.app.state.settings


async def hold_database_slot(request: Request) -> AsyncIterator[None]:
    """One of ``API_THREADS`` slots (``app.state.database_slots``), held by a request that uses
    the database from its first dependency until its response is built.

    Sync endpoints run in a thread pool of API_THREADS threads, and FastAPI builds a sync
    endpoint's response in that pool too, while the endpoint's session still holds its
    connection. Without a bound, under more concurrent requests than threads every connection
    ends up held by a request waiting for a thread and every thread by a request waiting for a
    connection: 200 concurrent readers stalled until the pool's 30 s timeout (503). With at
    most API_THREADS requests past this point, and a pool of API_THREADS (+ overflow)
    connections, no request ever waits for a connection; the others wait here, holding
    neither a thread nor a connection.
    """
    async with request.app.state.database_slots:
        yield


# scope="function": released once the endpoint has returned and its response is built, before
# it is sent (a streamed archive does not hold a slot while it downloads).
DatabaseSlotDep = Annotated[None, Depends(hold_database_slot, scope="function")]


def get_db_session(request: Request, _slot: DatabaseSlotDep) -> Iterator[Session]:
    """One session per request; services commit, whatever is left uncommitted is rolled back."""
    with request.app.state.session_factory() as session:
        yield session


async def get_read_session(request: Request, _slot: DatabaseSlotDep) -> AsyncIterator[Session]:
    """A read-only session for an endpoint that only reads: on SQLite it takes no write lock,
    so reads never queue behind the workers' writes (app.db). The key check of the request
    (app.api.auth.require_read) reads in it too.

    Opening a session does no I/O (it connects at its first query), so it opens here, on the
    event loop; closing it hands its connection back to the pool, which rolls the transaction
    back on the database: that runs in the thread pool, as every other database call does."""
    session = request.app.state.read_session_factory()
    try:
        yield session
    finally:
        # Shielded: a cancelled request still gives its connection back.
        with anyio.CancelScope(shield=True):
            await anyio.to_thread.run_sync(session.close)


async def get_store(request: Request) -> ArtifactStore:
    return request.app.state.store


async def get_localizers(request: Request) -> LocalizerCache:
    return request.app.state.localizers


SettingsDep = Annotated[Settings, Depends(get_app_settings)]
# scope="function": the session (and its connection) is closed with the slot, before the
# response is sent.
SessionDep = Annotated[Session, Depends(get_db_session, scope="function")]
ReadSessionDep = Annotated[Session, Depends(get_read_session, scope="function")]
StoreDep = Annotated[ArtifactStore, Depends(get_store)]
LocalizersDep = Annotated[LocalizerCache, Depends(get_localizers)]
