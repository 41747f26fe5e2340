"""``slimloc worker``: N dramatiq consumer processes under one master, each replaced when it dies.

dramatiq's own master (``dramatiq`` CLI) stops every worker process when one of them dies, and
its processes outlive a master that is SIGKILLed. This one keeps the siblings of a crashed
process running and starts a replacement (after recovering the dead process's job at once, as
the embedded pool does), and its processes die with it: each asks the kernel for SIGTERM when
the master goes (PR_SET_PDEATHSIG), hands its running job back and exits within
``_ORPHAN_EXIT_S``.

SIGTERM or SIGINT to the master: each process gets SIGTERM, hands its running job back to the
queue (workers.broker.RecoveryMiddleware) and exits; after ``shutdown_timeout_s`` the
stragglers are killed.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import random
import signal
import socket
import threading
import time
from typing import Any

from app.config import Settings
from workers import health
from workers.lifeline import die_with_parent

logger = logging.getLogger(__name__)

_ORPHAN_EXIT_S = 1.5
# A process that dies sooner than this after its start is restarted with a growing delay (up to
# _MAX_RESTART_DELAY_S), so a process that cannot start (Redis unreachable) does not spin.
_HEALTHY_AFTER_S = 10.0
_MAX_RESTART_DELAY_S = 30.0


def _consumer_main(threads: int, master_pid: int) -> None:
    """One dramatiq worker process: consume ``run_job`` messages with ``threads`` threads."""
    stopping = threading.Event()

    def on_sigterm(_signum: int, _frame: Any) -> None:
        stopping.set()
        if os.getppid() != master_pid:
            # Our master is gone (PR_SET_PDEATHSIG): hand the job back, but go in any case.
            deadline = threading.Timer(_ORPHAN_EXIT_S, os._exit, args=(3,))
            deadline.daemon = True
            deadline.start()

    signal.signal(signal.SIGTERM, on_sigterm)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(signal.SIGTERM, parent_pid=master_pid)
    random.seed()  # forked: do not share the master's random state (dramatiq's backoff jitter)

    import dramatiq

    from workers.broker import broker

    broker.emit_after("process_boot")
    worker = dramatiq.Worker(broker, worker_threads=threads)
    # Prefetch no more messages than there are threads (dramatiq's default is twice as many):
    # a job is long, and a message prefetched behind it would wait while other workers idle.
    worker.queue_prefetch = threads
    worker.start()
    heartbeat = health.Heartbeat(master_pid)
    while not stopping.wait(0.5):
        # Beat only while dramatiq consumes: a dead consumer or worker thread fails the check.
        if all(thread.is_alive() for thread in [*worker.consumers.values(), *worker.workers]):
            heartbeat.beat()
    worker.stop()
    broker.close()


class ConsumerPool:
    """The master's view of its consumer processes (single-threaded: it forks them)."""

    def __init__(self, settings: Settings, processes: int, threads: int) -> None:
        self.settings = settings
        self.size = processes
        self.threads = threads
        # fork: a consumer starts in milliseconds with the master's modules; the master runs no
        # other thread, so no lock can be inherited held.
        self._context = multiprocessing.get_context("fork")
        self._processes: list[Any] = []
        self._started_at: list[float] = []
        self._delay: list[float] = []
        self.restarts = 0

    def _spawn(self) -> Any:
        process = self._context.Process(
            target=_consumer_main,
            args=(self.threads, os.getpid()),
            name="slimloc-consumer",
            daemon=False,
        )
        process.start()
        return process

    def start(self) -> None:
        # A restarted container keeps /tmp and gives its master the same pid: no old beats.
        health.remove_pool(os.getpid())
        self._processes = [self._spawn() for _ in range(self.size)]
        self._started_at = [time.monotonic()] * self.size
        self._delay = [0.0] * self.size
        health.write_pool(os.getpid(), self.pids)

    def replace_dead(self) -> None:
        """Restart every process that exited (its job recovered first); never stop the others."""
        now = time.monotonic()
        for index, process in enumerate(self._processes):
            if process.exitcode is None:
                continue
            if now - self._started_at[index] < _HEALTHY_AFTER_S:
                self._delay[index] = min(max(2 * self._delay[index], 1.0), _MAX_RESTART_DELAY_S)
            else:
                self._delay[index] = 0.0
            if now < self._started_at[index] + self._delay[index]:
                continue  # not yet: it died young, wait out its delay
            logger.warning(
                "worker process pid %s exited with %s; starting another",
                process.pid,
                process.exitcode,
            )
            self._recover(process.pid)
            (health.pool_dir(os.getpid()) / str(process.pid)).unlink(missing_ok=True)
            process.close()
            self._processes[index] = self._spawn()
            self._started_at[index] = time.monotonic()
            self.restarts += 1
            health.write_pool(os.getpid(), self.pids)

    def _recover(self, pid: int) -> None:
        from app.db import make_engine, session_factory
        from app.jobs import recover_jobs_of_worker

        # A private engine, disposed at once: the next fork must not inherit its connections.
        engine = make_engine(self.settings.database_url)
        try:
            with session_factory(engine)() as session:
                recover_jobs_of_worker(
                    session=session,
                    settings=self.settings,
                    worker=f"{socket.gethostname()}:{pid}",
                )
        except Exception:
            logger.exception("could not recover the jobs of worker process pid %s", pid)
        finally:
            engine.dispose()

    def stop(self, timeout: float) -> None:
        for process in self._processes:
            if process.exitcode is None:
                os.kill(process.pid, signal.SIGTERM)
        deadline = time.monotonic() + timeout
        for process in self._processes:
            process.join(max(deadline - time.monotonic(), 0.1))
        for process in self._processes:
            if process.exitcode is None:
                logger.warning("worker process pid %s did not stop; killing it", process.pid)
                process.kill()
                process.join(5)

    @property
    def pids(self) -> list[int]:
        return [p.pid for p in self._processes if p.pid is not None]


def run_consumers(
    settings: Settings, *, processes: int, threads: int, shutdown_timeout_s: float = 60.0
) -> int:
    """Run the consumer processes until SIGTERM or SIGINT; returns the exit status (0)."""
    stopping = threading.Event()
    received: list[str] = []

    def on_signal(signum: int, _frame: Any) -> None:
        received.append(signal.Signals(signum).name)
        logger.info("received %s; stopping the worker processes", received[-1])
        stopping.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    pool = ConsumerPool(settings, processes, threads)
    pool.start()
    logger.info("started %d worker process(es): %s", processes, pool.pids)
    exporter = None
    if settings.metrics_port:
        exporter = start_metrics_exporter(settings.host, settings.metrics_port)
    try:
        while not stopping.wait(0.2):
            pool.replace_dead()
    finally:
        pool.stop(shutdown_timeout_s)
        if exporter is not None:
            exporter.terminate()
            exporter.join(5)
        health.remove_pool(os.getpid())
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    logger.info("slimloc worker: stopped (%s)", received[0] if received else "no signal")
    return 0


def _serve_metrics(host: str, port: int, master_pid: int) -> None:
    """The metrics exporter process: the consumers' metrics (their multiprocess folder) at
    ``http://host:port/metrics`` until SIGTERM or its master's death."""
    stopped = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stopped.set())
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(signal.SIGTERM, parent_pid=master_pid)
    from prometheus_client import CollectorRegistry, start_http_server
    from prometheus_client.multiprocess import MultiProcessCollector

    registry = CollectorRegistry()
    MultiProcessCollector(registry)
    server, _thread = start_http_server(port, addr=host, registry=registry)
    stopped.wait()
    server.shutdown()


def start_metrics_exporter(host: str, port: int) -> Any:
    """Serve the consumers' metrics on ``host:port`` from a process of its own: the master
    stays single-threaded (it forks the consumers), the exporter's HTTP thread lives elsewhere."""
    process = multiprocessing.get_context("fork").Process(
        target=_serve_metrics, args=(host, port, os.getpid()), name="slimloc-metrics", daemon=True
    )
    process.start()
    logger.info("serving the worker metrics at http://%s:%d/metrics", host, port)
    return process
