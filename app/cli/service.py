"""``slimloc serve`` (the HTTP API plus embedded workers) and ``slimloc worker`` (scale-out)."""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from app.core.errors import InputError


def register(subparsers: Any) -> None:
    serve = subparsers.add_parser(
        "serve",
        help="run the HTTP API (and, without QUEUE_URL, its worker processes)",
        description="Run the HTTP API with uvicorn. Migrations are applied first. Without "
        "QUEUE_URL the API starts --workers worker processes that run the jobs; with "
        "QUEUE_URL=redis://... jobs go to `slimloc worker` processes instead.",
    )
    serve.add_argument("--host", help="address to listen on (default: HOST or 127.0.0.1)")
    serve.add_argument("--port", type=int, help="port to listen on (default: PORT or 8000)")
    serve.add_argument(
        "--workers",
        type=int,
        help="embedded worker processes (default: WORKERS or 2; 0 runs no jobs)",
    )
    serve.add_argument(
        "--insecure",
        action="store_true",
        help="allow AUTH=off on an address other than loopback (anyone who reaches the port "
        "is an admin)",
    )
    serve.set_defaults(handler=serve_command)

    worker = subparsers.add_parser(
        "worker",
        help="run jobs from the Redis queue (scale-out; needs QUEUE_URL)",
        description="Consume jobs from the dramatiq Redis queue at QUEUE_URL. Run any number of "
        "these on any machines that share DATABASE_URL and STORAGE_DIR with the API.",
    )
    worker.add_argument("--processes", type=int, help="worker processes (default: WORKERS or 2)")
    worker.add_argument(
        "--threads",
        type=int,
        default=1,
        help="jobs per process at a time (default 1: jobs are CPU-bound)",
    )
    worker.set_defaults(handler=worker_command)

    warm_up = subparsers.add_parser(
        "warm-up",
        help="compile the numba kernels into their cache (image build)",
        description="Compile the greedy keyframe and point-cover kernels (numba) into their "
        "cache (NUMBA_CACHE_DIR, else __pycache__ beside the sources), so that no job compiles "
        "them: run once when the image is built. Workers also do it when they start.",
    )
    warm_up.set_defaults(handler=warm_up_command)


def _positive(value: int | None, field: str, *, minimum: int = 1) -> None:
    if value is not None and value < minimum:
        raise InputError(f"must be an integer >= {minimum}, got {value}", field=field)


def import_native_libraries() -> None:
    """Import pycolmap now, in the main thread, and put Python's SIGTERM handling back.

    pycolmap's glog installs a native handler for SIGTERM when it is imported: a SIGTERM then
    prints "SIGTERM received", dumps a stack and kills the process, skipping uvicorn's orderly
    shutdown (the embedded workers are not stopped, the running jobs not handed back). The
    first /localize would import it in a request thread, where Python cannot reinstall its own
    handler (signal.signal works in the main thread only); imported here, before uvicorn
    installs its handlers, it changes nothing.
    """
    previous = signal.getsignal(signal.SIGTERM)
    import pycolmap  # noqa: F401

    signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


def use_metrics_dir(folder: Path) -> Path:
    """Make ``folder`` the multiprocess metrics folder (app.metrics) of this process and the
    ones it starts, emptied of an earlier run's files; ``PROMETHEUS_MULTIPROC_DIR`` wins when
    set. Runs before anything imports ``prometheus_client``, which picks its storage at import
    (a process that imported it already keeps its values to itself: a warning says so)."""
    chosen = Path(os.environ.get("PROMETHEUS_MULTIPROC_DIR") or folder).resolve()
    chosen.mkdir(parents=True, exist_ok=True)
    for stale in chosen.glob("*.db"):
        stale.unlink(missing_ok=True)
    os.environ["PROMETHEUS_MULTIPROC_DIR"] = str(chosen)
    if "prometheus_client" in sys.modules:
        logging.getLogger(__name__).warning(
            "prometheus_client was imported before its folder was set: this process's metrics "
            "are not shared"
        )
    return chosen


def _start_up(settings: Any, role: str) -> None:
    """What `serve` and `worker` do first: logging, the metrics folder, the migrations (waiting
    up to DB_CONNECT_TIMEOUT_S for the database server)."""
    from app.db import DatabaseUnreachableError, migrate
    from app.logs import configure_logging

    configure_logging(log_format=settings.log_format, level=settings.log_level)
    use_metrics_dir(Path(settings.metrics_dir) / role)
    try:
        migrate(settings.database_url, connect_timeout_s=settings.db_connect_timeout_s)
    except DatabaseUnreachableError as error:
        raise SystemExit(f"slimloc {role}: error: {error}") from None


class _Stopped(BaseException):  # noqa: N818 -- a signal, not an error
    """SIGTERM or SIGINT reached a command outside the handlers of uvicorn or the pool. A
    BaseException, like KeyboardInterrupt: code that wraps any Exception it meets (SQLAlchemy's
    mapper set-up) must not turn it into an error of its own."""


@contextlib.contextmanager
def _stop_quietly(command: str) -> Iterator[None]:
    """End ``command`` on SIGTERM or SIGINT with one log line, whenever the signal comes: during
    start-up (migrations, imports), before uvicorn or the consumer pool put in their own
    handlers, and after uvicorn's orderly shutdown, which raises the signal it caught again
    (the default action would end the process by that signal, or print a KeyboardInterrupt
    trace)."""

    def stop(signum: int, _frame: Any) -> None:
        raise _Stopped(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield
    except _Stopped as received:
        logging.getLogger(__name__).info("slimloc %s: stopped (%s)", command, received)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


# Seconds an idle kept-alive HTTP connection stays open (see serve_command).
KEEP_ALIVE_S = 75


def serve_command(args: argparse.Namespace) -> int:
    with _stop_quietly("serve"):
        _serve(args)
    return 0


def _serve(args: argparse.Namespace) -> None:
    import uvicorn

    from app.config import get_settings

    _positive(args.workers, "--workers", minimum=0)
    _positive(args.port, "--port", minimum=0)
    # create_app reads the settings itself: pass the options on through the environment.
    for name, value in (("HOST", args.host), ("PORT", args.port), ("WORKERS", args.workers)):
        if value is not None:
            os.environ[name] = str(value)
    get_settings.cache_clear()
    settings = get_settings()
    if settings.auth == "off" and not _is_loopback(settings.host) and not args.insecure:
        raise InputError(
            f"AUTH=off would let anyone who reaches {settings.host} act as admin; set "
            "AUTH=required (the default) or pass --insecure",
            field="--host",
        )
    _start_up(settings, "serve")
    if settings.auth == "required":
        _print_bootstrap_key(settings.database_url)
    import_native_libraries()
    uvicorn.run(
        "app.main:create_app",
        factory=True,
        host=settings.host,
        port=settings.port,
        log_level=settings.log_level.lower(),
        # Our logging (app.logs) stays: uvicorn's records go through the same handler.
        log_config=None,
        # httptools (C) parses HTTP instead of h11 (pure Python), uvloop (libuv) runs the event
        # loop: under 50-200 concurrent readers both were a visible share of the API's CPU
        # (docs/benchmarks.md, "Read endpoints under load").
        http="httptools",
        loop="uvloop",
        # A kept-alive connection stays open this long after a response (uvicorn's default:
        # 5 s). It must outlast the client's own idle limit plus the time the client takes to
        # read a response and send the next request, or the server closes a connection the
        # client is reusing and the client sees a disconnect without a response: at 200
        # concurrent readers on 2 cores a client lags by seconds. 75 s, as nginx's default,
        # is above the usual 60 s idle timeout of a load balancer in front.
        timeout_keep_alive=KEEP_ALIVE_S,
    )


def _is_loopback(host: str) -> bool:
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a host name: it may resolve to anything


def _print_bootstrap_key(database_url: str) -> None:
    """First start with AUTH=required: create an admin key and show it, this once."""
    from app.db import get_engine, session_factory
    from app.services.keys import create_bootstrap_key

    with session_factory(get_engine(database_url))() as session:
        token = create_bootstrap_key(session=session)
    if token is not None:
        # print, not the logger: the key is for the operator's eyes, not for log files.
        print(
            "slimloc serve: no API key existed, so an admin key was created. It is shown only "
            f"now; send it as 'Authorization: Bearer <key>':\n\n    {token}\n",
            flush=True,
        )


def worker_command(args: argparse.Namespace) -> int:
    _positive(args.processes, "--processes")
    _positive(args.threads, "--threads")
    with _stop_quietly("worker"):
        return _work(args)
    return 0  # stopped by a signal before the consumers ran


def _work(args: argparse.Namespace) -> int:
    from app.config import get_settings

    settings = get_settings()
    if settings.queue_url is None:
        raise InputError(
            "is not set: `slimloc worker` consumes a Redis queue "
            "(QUEUE_URL=redis://host:6379/0); without one, `slimloc serve` runs the jobs itself",
            field="QUEUE_URL",
        )
    _start_up(settings, "worker")
    # Imported after _start_up: they import prometheus_client, whose folder it sets.
    from app.db import make_engine, session_factory
    from app.jobs import recover_stale_jobs
    from workers.supervisor import run_consumers

    # A private engine, disposed before the worker processes are forked (no shared connections).
    engine = make_engine(settings.database_url)
    try:
        with session_factory(engine)() as session:
            recover_stale_jobs(session=session, settings=settings)
    finally:
        engine.dispose()
    processes = args.processes or max(settings.workers, 1)
    return run_consumers(settings, processes=processes, threads=args.threads)


def warm_up_command(args: argparse.Namespace) -> int:
    from app.core.warmup import warm_up_kernels

    cache = os.environ.get("NUMBA_CACHE_DIR") or "__pycache__ beside the sources"
    timings = warm_up_kernels()
    parts = ", ".join(f"{name} {seconds:.2f} s" for name, seconds in timings.items())
    print(f"numba kernels ready ({parts}); cache: {cache}")
    return 0
