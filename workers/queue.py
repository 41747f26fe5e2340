"""The consuming side of the job queue: embedded worker processes, or the dramatiq actor.

The sending side is :mod:`app.queue`. Both modes run the same :func:`workers.tasks.execute_job`;
they differ only in who hands it the job id:

- **embedded** (``QUEUE_URL`` unset): ``slimloc serve`` starts :class:`WorkerPool`, a few
  worker processes that claim queued rows from the SQL table themselves (an atomic conditional
  UPDATE; SKIP LOCKED on PostgreSQL). :meth:`EmbeddedQueue.enqueue` only wakes them early; they
  also poll every ``poll_interval_s``, so a job committed by another process is found anyway.
- **scale-out** (``QUEUE_URL=redis://...``): the job id is sent to the dramatiq actor
  ``run_job`` on a RedisBroker, consumed by ``slimloc worker`` processes on any machine. dramatiq
  acknowledges a message only after the actor returns, so a worker killed mid-job leaves its
  message unacknowledged; once its Redis heartbeat is older than ``queue_heartbeat_timeout_s``
  another worker's broker maintenance puts the message back on the queue.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
import time
from typing import Any

from app.config import Settings
from app.queue import ACTOR_NAME, broker_for, local_wake_events
from workers.lifeline import Lifeline

logger = logging.getLogger(__name__)

# How long a worker whose owner died (server or `slimloc worker` master) may take to hand its
# job back before it is ended anyway: within the 2 s in which nothing may outlive its owner.
_ORPHAN_EXIT_S = 1.5


# Set when this dramatiq worker process shuts down (SIGTERM): its running job is handed back to
# the queue instead of holding up the shutdown (see workers.broker.RecoveryMiddleware).
WORKER_SHUTDOWN = threading.Event()


def declare_actor(broker, settings: Settings):  # type: ignore[no-untyped-def]
    """The ``run_job(job_id)`` actor on ``broker``: a thin wrapper around execute_job.

    execute_job records every failure of the job itself in its row and returns, so the message
    is acknowledged; it raises only when the job row cannot be reached (database down), and
    then dramatiq retries the message with backoff.
    """
    import dramatiq

    def run_job(job_id: str) -> None:
        from workers.tasks import execute_job

        execute_job(job_id, settings=settings, shutdown=WORKER_SHUTDOWN)

    return dramatiq.actor(
        run_job,
        actor_name=ACTOR_NAME,
        queue_name=settings.queue_name,
        broker=broker,
        max_retries=retries_for_window(settings.queue_retry_window_s),
        min_backoff=RETRY_MIN_BACKOFF_MS,
        max_backoff=RETRY_MAX_BACKOFF_MS,
    )


RETRY_MIN_BACKOFF_MS = 1_000
RETRY_MAX_BACKOFF_MS = 30_000


def shortest_retry_delays_ms(retries: int) -> list[int]:
    """The shortest delays dramatiq's Retries middleware can draw for the first ``retries``
    retries: ``compute_backoff`` gives ``min_backoff * 2**k`` times a jitter in [1, 2), and a
    value above ``max_backoff`` becomes ``max_backoff`` times a jitter in [0.5, 1), so retry k
    waits at least ``min_backoff * 2**k``, or ``min(that, max_backoff / 2)`` where the jitter
    can overflow."""
    delays = []
    for attempt in range(retries):
        base = RETRY_MIN_BACKOFF_MS * 2**attempt
        can_overflow = 2 * base > RETRY_MAX_BACKOFF_MS
        delays.append(min(base, RETRY_MAX_BACKOFF_MS // 2) if can_overflow else base)
    return delays


def retries_for_window(window_s: float) -> int:
    """The fewest retries whose shortest delays add up to ``window_s``: a message keeps being
    retried through a database outage at least that long."""
    retries = 1
    while sum(shortest_retry_delays_ms(retries)) < window_s * 1000:
        retries += 1
    return retries


_actors: dict[tuple, Any] = {}
_actors_lock = threading.Lock()


def dramatiq_actor(settings: Settings) -> Any:
    """The process's ``run_job`` actor, on the process's broker for ``settings``, made once."""
    broker = broker_for(settings)
    key = (id(broker), settings.queue_name)
    with _actors_lock:
        if key not in _actors:
            _actors[key] = declare_actor(broker, settings)
        return _actors[key]


# ------------------------------------------------------------------------------ worker pool


def _embedded_worker_main(settings: Settings, wake: Any, stop: Any, lifeline: Lifeline) -> None:
    """Body of one embedded worker process: claim queued jobs and run them until ``stop``.

    The process ends with the server even when the server is SIGKILLed: ``lifeline`` (its write
    end is the server's alone) breaks, the worker hands its job back and exits within
    ``_ORPHAN_EXIT_S``; its job process dies with it (PR_SET_PDEATHSIG).
    """
    from app.db import get_engine, session_factory
    from app.jobs import claim_next_job, reconcile, worker_identity
    from app.logs import configure_logging
    from workers.tasks import execute_job, load_handler_modules

    # SIGTERM (pool stop, or a service manager) ends the loop; a running job is handed back.
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Started by the forkserver, a fresh interpreter: the server's logging is not inherited.
    configure_logging(log_format=settings.log_format, level=settings.log_level)
    lifeline.watch(stop.set, exit_after_s=_ORPHAN_EXIT_S)
    load_handler_modules(settings)
    make_session = session_factory(get_engine(settings.database_url))
    worker = worker_identity()
    next_recovery = 0.0
    while not stop.is_set():
        try:
            with make_session() as session:
                if time.monotonic() >= next_recovery:
                    reconcile(session=session, settings=settings)
                    next_recovery = time.monotonic() + float(settings.recovery_interval_s or 1.0)
                job_id = claim_next_job(session=session, worker=worker)
            if job_id is not None:
                execute_job(job_id, settings=settings, claimed=True, shutdown=stop)
                continue
        except Exception:
            logger.exception("embedded worker %s: error while looking for jobs", worker)
            time.sleep(settings.poll_interval_s)
        if wake.wait(settings.poll_interval_s):
            wake.clear()


class WorkerPool:
    """``processes`` embedded worker processes, restarted when one dies.

    A process that dies (killed, out of memory) has its running job recovered at once -- the
    pool knows it is dead, so it does not wait for the heartbeat to go stale -- and a fresh
    process takes its place.
    """

    def __init__(self, settings: Settings, processes: int | None = None) -> None:
        self.settings = settings
        self.size = settings.workers if processes is None else processes
        from workers.tasks import forkserver_context

        # Worker processes fork from the forkserver (started once per API process, with the
        # worker modules imported), not from the API process, which runs threads.
        self._context = forkserver_context()
        self.wake = self._context.Event()
        self._stop = self._context.Event()
        # Held by this (the server's) process only: the workers exit when it goes.
        self._lifeline = Lifeline(self._context)
        self._processes: list[Any] = []
        self._monitor: threading.Thread | None = None
        self._stopping = threading.Event()
        self.restarts = 0

    @property
    def pids(self) -> list[int]:
        return [p.pid for p in self._processes if p.pid is not None]

    def _spawn(self) -> Any:
        process = self._context.Process(
            target=_embedded_worker_main,
            args=(self.settings, self.wake, self._stop, self._lifeline),
            name="slimloc-worker",
            daemon=False,
        )
        process.start()
        return process

    def start(self) -> WorkerPool:
        self._processes = [self._spawn() for _ in range(self.size)]
        local_wake_events.append(self.wake)
        self._monitor = threading.Thread(
            target=self._watch, name="slimloc-worker-pool", daemon=True
        )
        self._monitor.start()
        return self

    def _watch(self) -> None:
        from app.db import get_engine, session_factory
        from app.jobs import recover_jobs_of_worker, worker_identity

        make_session = session_factory(get_engine(self.settings.database_url))
        host = worker_identity().split(":")[0]
        while not self._stopping.wait(0.5):
            for index, process in enumerate(self._processes):
                if process.is_alive() or self._stopping.is_set():
                    continue
                logger.warning(
                    "embedded worker pid %s exited with %s; restarting it",
                    process.pid,
                    process.exitcode,
                )
                try:
                    with make_session() as session:
                        recover_jobs_of_worker(
                            session=session, settings=self.settings, worker=f"{host}:{process.pid}"
                        )
                except Exception:
                    logger.exception("could not recover the jobs of pid %s", process.pid)
                process.close()
                self._processes[index] = self._spawn()
                self.restarts += 1
                self.wake.set()

    def stop(self, timeout: float = 30.0) -> None:
        """Stop the workers: each hands its running job back to the queue and exits."""
        self._stopping.set()
        if self._monitor is not None:
            self._monitor.join()
        self._stop.set()
        self.wake.set()
        deadline = time.monotonic() + timeout
        for process in self._processes:
            process.join(max(deadline - time.monotonic(), 0.1))
        for process in self._processes:
            if process.is_alive():
                logger.warning("embedded worker pid %s did not stop; killing it", process.pid)
                os.kill(process.pid, signal.SIGKILL)
                process.join(5)
        if self.wake in local_wake_events:
            local_wake_events.remove(self.wake)
        self._processes = []


def start_embedded_workers(settings: Settings, processes: int | None = None) -> WorkerPool:
    """Start the embedded worker pool of ``slimloc serve`` (``settings.workers`` processes)."""
    return WorkerPool(settings, processes).start()
