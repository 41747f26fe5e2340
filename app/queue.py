"""Where job ids go after their row commits: the sending side of the job queue.

Two modes, one interface (:class:`JobQueue`):

- **embedded** (``QUEUE_URL`` unset): the worker processes of ``slimloc serve``
  (``workers.queue.WorkerPool``) claim queued rows from the SQL table themselves;
  :meth:`EmbeddedQueue.enqueue` only wakes them early. Nothing can be lost in between.
- **scale-out** (``QUEUE_URL=redis://...``): the job id is a message to the dramatiq actor
  ``run_job`` on a RedisBroker under ``queue_namespace``, consumed by ``slimloc worker``
  processes (which declare the actor, ``workers.queue.declare_actor``). A message can be lost
  (Redis down at commit time, Redis restarted without persistence, retries used up): the
  workers' recovery loop compares the queued rows with :meth:`DramatiqQueue.pending_job_ids`
  and sends the missing ones again (``app.jobs.requeue_lost_queued``).

This module sits below the job state machine (``app.jobs``) and imports no worker code.
"""

from __future__ import annotations

import json
import threading
from typing import Any, Protocol

from app.config import Settings, get_settings

ACTOR_NAME = "run_job"


class JobQueue(Protocol):
    def enqueue(self, job_id: str) -> None: ...

    def check(self) -> None:
        """Raise when the queue is unreachable (readiness probe)."""
        ...

    def pending_job_ids(self) -> set[str] | None:
        """Job ids that have a message waiting or in progress; None when the queue cannot lose
        a job (embedded) and nothing needs re-sending."""
        ...


# ------------------------------------------------------------------------------ embedded

# Wake-up events of the worker pools running in this process (normally one, started by
# `serve`); workers.queue.WorkerPool adds its own here.
local_wake_events: list[Any] = []


class EmbeddedQueue:
    """Jobs are claimed from the SQL table by the embedded worker processes."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings

    def enqueue(self, job_id: str) -> None:
        for wake in list(local_wake_events):
            wake.set()

    def check(self) -> None:
        return None

    def pending_job_ids(self) -> set[str] | None:
        return None


# ------------------------------------------------------------------------------ dramatiq


def redis_broker(settings: Settings):  # type: ignore[no-untyped-def]
    """A RedisBroker for ``settings.queue_url`` under its own key namespace.

    dramatiq's TimeLimit middleware is left out: it raises an exception asynchronously in the
    worker thread, which cannot interrupt C code (HiGHS, OpenCV) and would leave the job's child
    process running. Jobs are bounded by the solver's own ``time_limit`` instead.
    """
    from dramatiq.brokers.redis import RedisBroker
    from dramatiq.middleware import TimeLimit, default_middleware

    return RedisBroker(
        url=settings.queue_url,
        namespace=settings.queue_namespace,
        heartbeat_timeout=int(settings.queue_heartbeat_timeout_s * 1000),
        maintenance_chance=settings.queue_maintenance_chance,
        middleware=[m() for m in default_middleware if m is not TimeLimit],
    )


_brokers: dict[tuple, Any] = {}
_brokers_lock = threading.Lock()


def broker_for(settings: Settings) -> Any:
    """The process's RedisBroker for ``settings``' queue, made once (one connection pool)."""
    key = (
        settings.queue_url,
        settings.queue_namespace,
        settings.queue_heartbeat_timeout_s,
        settings.queue_maintenance_chance,
    )
    with _brokers_lock:
        if key not in _brokers:
            _brokers[key] = redis_broker(settings)
        return _brokers[key]


class DramatiqQueue:
    """Jobs are messages to the ``run_job`` actor on a RedisBroker."""

    def __init__(self, settings: Settings) -> None:
        assert settings.queue_url is not None
        self.settings = settings
        self.broker = broker_for(settings)

    def enqueue(self, job_id: str) -> None:
        from dramatiq import Message

        # The message an actor's send() would build; the sender need not declare the actor.
        self.broker.enqueue(
            Message(
                queue_name=self.settings.queue_name,
                actor_name=ACTOR_NAME,
                args=(job_id,),
                kwargs={},
                options={},
            )
        )

    def check(self) -> None:
        self.broker.client.ping()

    def pending_job_ids(self) -> set[str] | None:
        """Job ids of the messages RedisBroker holds for the queue: waiting, delayed (retry
        backoff) or being processed (a message's body stays in the ``.msgs`` hash until it
        is acknowledged)."""
        client = self.broker.client
        namespace = self.settings.queue_namespace
        names = (self.settings.queue_name, f"{self.settings.queue_name}.DQ")
        pending: set[str] = set()
        for name in names:
            for body in client.hvals(f"{namespace}:{name}.msgs"):
                try:
                    args = json.loads(body).get("args") or []
                except (ValueError, AttributeError):
                    continue
                if args:
                    pending.add(str(args[0]))
        return pending


def get_queue(settings: Settings | None = None) -> JobQueue:
    """The queue ``settings`` describe: embedded unless ``QUEUE_URL`` is set."""
    settings = settings or get_settings()
    if settings.queue_url is None:
        return EmbeddedQueue(settings)
    return DramatiqQueue(settings)
