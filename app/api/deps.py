"""Request dependencies as ``Annotated`` aliases; the objects live on ``app.state``
(set by :func:`app.main.create_app`), so two apps with different settings (tests: SQLite and
PostgreSQL) can run in one process."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Request
from sqlalchemy.orm import Session

from app.config import Settings
from app.services.localization import LocalizerCache
from app.store import ArtifactStore


def get_app_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_db_session(request: Request) -> Iterator[Session]:
    """One session per request; services commit, whatever is left uncommitted is rolled back."""
    with request.app.state.session_factory() as session:
        yield session


def get_read_session(request: Request) -> Iterator[Session]:
    """A read-only session for an endpoint that only reads: on SQLite it takes no write lock,
    so reads never queue behind the workers' writes (app.db)."""
    with request.app.state.read_session_factory() as session:
        yield session


def get_store(request: Request) -> ArtifactStore:
    return request.app.state.store


def get_localizers(request: Request) -> LocalizerCache:
    return request.app.state.localizers


SettingsDep = Annotated[Settings, Depends(get_app_settings)]
SessionDep = Annotated[Session, Depends(get_db_session)]
ReadSessionDep = Annotated[Session, Depends(get_read_session)]
StoreDep = Annotated[ArtifactStore, Depends(get_store)]
LocalizersDep = Annotated[LocalizerCache, Depends(get_localizers)]
