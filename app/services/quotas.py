"""Per-key limits: stored bytes (``QUOTA_BYTES``), jobs queued or running at once
(``QUOTA_JOBS``) and the ``/localize`` rate (``LOCALIZE_RATE``, a token bucket). 0 means
unlimited; every key is counted, admin keys included (one rule, no exceptions to remember);
with ``AUTH=off`` there is no key and nothing is counted.

Stored bytes of a key: what its datasets hold (the extracted upload plus the full database its
index job built) and the versions of the databases it owns. The bytes of an upload are known
once it is extracted, so an upload that would cross the quota is refused then (and leaves
nothing behind); a reduction's size is known only when it is done, so a new reduction is
refused once the quota is reached, and the last one may end a little over it.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.config import Settings
from app.models import ApiKey, Database, Dataset, Job, Version
from app.services.errors import LimitError
from app.services.keys import Caller

# What a client is told to wait when it has QUOTA_JOBS jobs queued or running: jobs take
# seconds to minutes, so a shorter hint only makes it poll.
JOBS_RETRY_AFTER_S = 30


def _dataset_bytes(dataset: Dataset, index_job: Job | None) -> int:
    upload = int((dataset.info or {}).get("archive_bytes") or 0)
    result = (index_job.result or {}) if index_job is not None else {}
    database = int((result.get("stats") or {}).get("bytes") or 0)
    return upload + database


def stored_bytes(*, session: Session, key_id: str) -> int:
    """Bytes stored on behalf of ``key_id`` (see the module docstring for what counts)."""
    datasets = session.execute(
        select(Dataset, Job)
        .outerjoin(Job, Job.id == Dataset.index_job_id)
        .where(Dataset.owner_key_id == key_id)
    ).all()
    versions = session.scalar(
        select(func.coalesce(func.sum(Version.size_bytes), 0))
        .join(Database, Database.name == Version.name)
        .where(Database.owner_key_id == key_id)
    )
    return sum(_dataset_bytes(dataset, job) for dataset, job in datasets) + int(versions or 0)


def check_upload_bytes(
    *, session: Session, settings: Settings, owner: Caller, adding: int, field: str
) -> None:
    """413 when storing ``adding`` more bytes would take ``owner`` over QUOTA_BYTES."""
    if owner.key_id is None or not settings.quota_bytes:
        return
    used = stored_bytes(session=session, key_id=owner.key_id)
    if used + adding > settings.quota_bytes:
        raise LimitError(
            f"this upload ({adding} bytes) would take the key's stored bytes from {used} over "
            f"QUOTA_BYTES = {settings.quota_bytes}; delete datasets or versions first",
            code="quota_bytes_exceeded",
            retry_after=None,
            field=field,
        )


def check_room_left(*, session: Session, settings: Settings, owner: Caller) -> None:
    """413 when ``owner`` has already reached QUOTA_BYTES (a new reduction would add more)."""
    if owner.key_id is None or not settings.quota_bytes:
        return
    used = stored_bytes(session=session, key_id=owner.key_id)
    if used >= settings.quota_bytes:
        raise LimitError(
            f"the key stores {used} bytes, at or over QUOTA_BYTES = {settings.quota_bytes}; "
            "delete datasets or versions before queueing more work",
            code="quota_bytes_exceeded",
            retry_after=None,
        )


def check_job_quota(*, session: Session, settings: Settings, owner_key_id: str | None) -> None:
    """429 when ``owner_key_id`` already has QUOTA_JOBS jobs queued or running.

    The key's row is locked first (``SELECT ... FOR UPDATE`` on PostgreSQL; SQLite's
    ``BEGIN IMMEDIATE`` already serializes writers), so two concurrent requests of one key
    cannot both take the last slot.
    """
    if owner_key_id is None or not settings.quota_jobs:
        return
    session.execute(select(ApiKey.id).where(ApiKey.id == owner_key_id).with_for_update())
    active = session.scalar(
        select(func.count())
        .select_from(Job)
        .where(Job.owner_key_id == owner_key_id, Job.status.in_(("queued", "running")))
    )
    if int(active or 0) >= settings.quota_jobs:
        raise LimitError(
            f"the key has {active} jobs queued or running, the most QUOTA_JOBS = "
            f"{settings.quota_jobs} allows; wait for one to finish or cancel one",
            code="quota_jobs_exceeded",
            retry_after=JOBS_RETRY_AFTER_S,
        )


class LocalizeRateLimiter:
    """A token bucket per key: ``rate`` tokens per second, at most ``max(1, rate)`` saved up
    (a burst of one second's worth); a query takes one token.

    The buckets live in the API process (a shared store would cost a round trip per query), so
    with several API processes a key gets ``LOCALIZE_RATE`` per process.
    """

    def __init__(self, rate: float, clock: Any = time.monotonic) -> None:
        self.rate = rate
        self.capacity = max(1.0, rate)
        self._clock = clock
        self._buckets: dict[str, tuple[float, float]] = {}  # key id -> (tokens, at)
        self._lock = threading.Lock()

    def take(self, caller: Caller) -> None:
        """Take a token for ``caller`` or raise 429 with the seconds until the next one."""
        if not self.rate or caller.key_id is None:
            return
        with self._lock:
            now = self._clock()
            tokens, at = self._buckets.get(caller.key_id, (self.capacity, now))
            tokens = min(self.capacity, tokens + (now - at) * self.rate)
            if tokens >= 1.0:
                self._buckets[caller.key_id] = (tokens - 1.0, now)
                return
            self._buckets[caller.key_id] = (tokens, now)
            wait = (1.0 - tokens) / self.rate
        raise LimitError(
            f"this key is over LOCALIZE_RATE = {self.rate:g} queries per second; retry after "
            f"{math.ceil(wait)} s",
            code="localize_rate_exceeded",
            retry_after=max(1, math.ceil(wait)),
        )
