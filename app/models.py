"""The service's tables: datasets, jobs, named databases and their immutable versions.

The job row is the truth about a job (status, progress, stage, attempts, heartbeat, error);
queues only carry job ids. Status values are shared by jobs and datasets.
"""

from __future__ import annotations

import uuid
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    CheckConstraint,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

JOB_STATUSES = ("queued", "running", "succeeded", "failed", "cancelled")
FINISHED_STATUSES = frozenset({"succeeded", "failed", "cancelled"})
JOB_KINDS = ("index", "reduction", "evaluation")
KEY_SCOPES = ("read", "write", "admin")


def utcnow() -> datetime:
    return datetime.now(UTC)


def new_id() -> str:
    return str(uuid.uuid4())


class UTCDateTime(TypeDecorator[datetime]):
    """A timezone-aware UTC timestamp on every backend (SQLite stores naive text)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetime stored in a UTC column")
        value = value.astimezone(UTC)
        # SQLite compares timestamps as text: store them all in one (naive UTC) format.
        return value.replace(tzinfo=None) if dialect.name == "sqlite" else value

    def process_result_value(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


def _status_check(name: str) -> CheckConstraint:
    values = ", ".join(f"'{status}'" for status in JOB_STATUSES)
    return CheckConstraint(f"status IN ({values})", name=name)


class Base(DeclarativeBase):
    pass


class Dataset(Base):
    """An uploaded image set (and optional SfM model), extracted under ``storage_path``.

    ``database_path`` is the full localization database the index job built from it, the
    source of every reduction. ``owner_key_id`` is the API key that uploaded it (None: uploaded
    with ``AUTH=off`` or before keys existed; only admin keys may delete it).
    """

    __tablename__ = "datasets"
    __table_args__ = (_status_check("ck_datasets_status"),)

    id: Mapped[str] = mapped_column(String(36), primary_key=True, default=new_id)
    name: Mapped[str] = mapped_column(String(255))
    status: Mapped[str] = mapped_column(String(16), default="queued")
    storage_path: Mapped[str] = mapped_column(Text)
    database_path: Mapped[str | None] = mapped_column(Text, default=None)
    images: Mapped[int] = mapped_column(Integer, default=0)
    places: Mapped[list[Any]] = mapped_column(JSON, default=list)
    points: Mapped[int] = mapped_column(Integer, default=0)
    errors: Mapped[list[Any]] = mapped_column(JSON, default=list)
    # What the upload contained (model format, member counts, ...): free-form, set by the upload.
    info: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    index_job_id: Mapped[str | None] = mapped_column(String(36), default=None)
    owner_key_id: Mapped[str | None] = mapped_column(String(36), default=None, index=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow, onupdate=utcnow)


class Job(Base):
    """One unit of background work; ``worker`` is ``host:pid`` of the process running it."""

    __tablename__ = "jobs"
    __table_args__ = (
        _status_check("ck_jobs_status"),
        Index("ix_jobs_status_created", "status", "created_at"),
        Index("ix_jobs_kind_status", "kind", "status"),
    )

    id: Mapped[str] = mapped_column(String(36), primary_key=True, default=new_id)
    kind: Mapped[str] = mapped_column(String(32))
    status: Mapped[str] = mapped_column(String(16), default="queued")
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    stage: Mapped[str | None] = mapped_column(String(255), default="queued")
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    max_attempts: Mapped[int] = mapped_column(Integer, default=3)
    heartbeat_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), default=None)
    worker: Mapped[str | None] = mapped_column(String(255), default=None)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    params: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)
    # {"code", "message", "field"?}: the same shape as an API error body.
    error: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)
    dataset_id: Mapped[str | None] = mapped_column(
        ForeignKey("datasets.id", ondelete="SET NULL"), default=None, index=True
    )
    owner_key_id: Mapped[str | None] = mapped_column(String(36), default=None, index=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), default=None)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), default=None)

    @property
    def finished(self) -> bool:
        return self.status in FINISHED_STATUSES


class Database(Base):
    """A named reduced database; its content lives in its versions. Its owner (the key whose
    job published its first version) alone, or an admin, may publish into it or delete it."""

    __tablename__ = "databases"

    name: Mapped[str] = mapped_column(String(255), primary_key=True)
    owner_key_id: Mapped[str | None] = mapped_column(String(36), default=None, index=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class Version(Base):
    """An immutable published version ``name``/``version`` of a database.

    UNIQUE(name, version) makes concurrent publishers take distinct numbers; UNIQUE(job_id)
    makes publishing idempotent (a re-delivered job finds its version and does nothing twice).
    """

    __tablename__ = "versions"
    __table_args__ = (
        UniqueConstraint("name", "version", name="uq_versions_name_version"),
        UniqueConstraint("job_id", name="uq_versions_job_id"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(ForeignKey("databases.name", ondelete="CASCADE"))
    version: Mapped[int] = mapped_column(Integer)
    job_id: Mapped[str | None] = mapped_column(String(36), default=None)
    dataset_id: Mapped[str | None] = mapped_column(String(36), default=None)
    kind: Mapped[str | None] = mapped_column(String(32), default=None)
    method: Mapped[str | None] = mapped_column(String(32), default=None)
    params: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    statistics: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    checksum: Mapped[str] = mapped_column(String(71))  # "sha256:" + 64 hex digits
    size_bytes: Mapped[int] = mapped_column(BigInteger)
    path: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class ApiKey(Base):
    """An API key. Only the SHA-256 of the token is stored (``key_hash``, hex): the token is
    shown once, when the key is created. A revoked key keeps its row (``revoked_at`` set) so
    that what it owns still names it."""

    __tablename__ = "api_keys"
    __table_args__ = (
        CheckConstraint("scope IN ('read', 'write', 'admin')", name="ck_api_keys_scope"),
    )

    id: Mapped[str] = mapped_column(String(36), primary_key=True, default=new_id)
    name: Mapped[str] = mapped_column(String(255))
    scope: Mapped[str] = mapped_column(String(16))
    key_hash: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    revoked_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), default=None)
