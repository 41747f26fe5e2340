"""Thin, idempotent task bodies: load the job row, skip if done, run the core, record the end.

:func:`execute_job` is what every worker runs for a job id (embedded pool or dramatiq actor).
The job's computation runs in a child process; the calling (supervising) process keeps the row
up to date while it runs:

- it heartbeats the row every ``heartbeat_interval_s`` with the child's latest progress and
  stage, and reads ``cancel_requested`` back;
- on a cancel request it sets the child's stop flag (the core's ``should_stop``: HiGHS is
  interrupted through ``solve_milp``'s callback, greedy loops check it between phases) and
  kills the child if it has not stopped after ``cancel_grace_s``;
- a child that crashes (segfault, out of memory, ``os._exit``) fails its job and nothing else;
- when the child succeeds, the supervisor publishes its output (a new database version, the
  dataset's index) and records the result in one transaction.

A job kind is a handler ``JOB_HANDLERS[kind](ctx: JobContext) -> dict`` that runs in the child
and sees no database, plus optionally ``JOB_PREPARERS[kind](session, job) -> dict`` (inputs
read from SQL before the child starts, e.g. the dataset's paths) and
``JOB_FINALIZERS[kind](session, job, store, output) -> dict`` (publishing, in the supervisor,
after the child succeeded; its return value is the job's ``result``). Kinds without a
finalizer store the handler's dict as the result.
"""

from __future__ import annotations

import contextlib
import errno
import importlib
import logging
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import timedelta
from pathlib import Path
from typing import Any

from sqlalchemy.exc import IntegrityError, InterfaceError, OperationalError
from sqlalchemy.orm import Session

from app import jobs
from app.config import Settings, get_settings
from app.core.errors import InputError, redact_paths
from app.jobs import JobCancelled
from app.logs import JOB_ID, configure_logging, job_context
from app.models import Dataset, Job, Version, utcnow
from app.queue import get_queue
from app.services.evaluations import JOB_KIND as EVALUATION_KIND
from app.services.evaluations import run_evaluation
from app.store import ArtifactStore
from workers.lifeline import die_with_parent

logger = logging.getLogger(__name__)
# Characters of an unexpected exception's message that a failed job records.
_ERROR_MESSAGE_CHARS = 300


@dataclass
class JobContext:
    """What a handler gets in its child process: no database, only data and two callbacks.

    ``work_dir`` is an empty directory inside the storage root for the job's output (a
    finalizer can publish it by rename); it is removed after the job unless published.
    """

    job_id: str
    kind: str
    params: dict[str, Any]
    inputs: dict[str, Any]
    work_dir: Path
    storage_root: Path
    settings: Settings
    dataset_id: str | None = None
    _progress: Callable[[float, str], None] | None = field(default=None, repr=False)
    _should_stop: Callable[[], bool] | None = field(default=None, repr=False)

    @property
    def storage(self) -> ArtifactStore:
        return ArtifactStore(self.storage_root)

    def progress(self, fraction: float, stage: str) -> None:
        """Report progress (0-1) and the current stage name; cheap, call it often."""
        if self._progress is not None:
            self._progress(float(fraction), str(stage))

    def should_stop(self) -> bool:
        """True once the job was cancelled: stop and raise JobCancelled (or return)."""
        return bool(self._should_stop and self._should_stop())


Handler = Callable[[JobContext], dict]
Preparer = Callable[[Session, Job], dict]
Finalizer = Callable[[Session, Job, ArtifactStore, dict], dict]

JOB_HANDLERS: dict[str, Handler] = {}
JOB_PREPARERS: dict[str, Preparer] = {}
JOB_FINALIZERS: dict[str, Finalizer] = {}


def register_job_kind(
    kind: str,
    handler: Handler,
    *,
    prepare: Preparer | None = None,
    finalize: Finalizer | None = None,
) -> None:
    """Add a job kind. ``handler`` must be a module-level function (the child imports it)."""
    JOB_HANDLERS[kind] = handler
    if prepare is not None:
        JOB_PREPARERS[kind] = prepare
    if finalize is not None:
        JOB_FINALIZERS[kind] = finalize


def load_handler_modules(settings: Settings) -> None:
    """Import ``settings.job_handler_modules`` (plugins that register more kinds)."""
    for module in settings.job_handler_modules:
        importlib.import_module(module)


# I/O errors that are the storage's state, not a bug: the job fails with the reason.
_STORAGE_ERRNOS = {
    errno.EROFS,
    errno.ENOSPC,
    errno.EDQUOT,
    errno.EIO,
    errno.EFBIG,
    errno.EACCES,
    errno.EPERM,
    errno.ESTALE,
}


def _error(code: str, message: str, field: str | None = None) -> dict[str, Any]:
    # What a job records is read by users: no server paths or source files (the log has them).
    error: dict[str, Any] = {"code": code, "message": redact_paths(message)}
    if field is not None:
        error["field"] = redact_paths(field)  # a core names the file it read: its name only
    return error


# ------------------------------------------------------------------------------ child side


@dataclass(frozen=True)
class _ChildSpec:
    handler: str  # "module:qualname"
    job_id: str
    kind: str
    params: dict[str, Any]
    inputs: dict[str, Any]
    work_dir: str
    storage_root: str
    settings: Settings
    dataset_id: str | None


def _resolve(reference: str) -> Handler:
    module_name, _, qualname = reference.partition(":")
    target: Any = importlib.import_module(module_name)
    for part in qualname.split("."):
        target = getattr(target, part)
    return target


def _child_main(
    spec: _ChildSpec, results: Any, alive: Any, alive_send: Any, stop: Any, supervisor_pid: int
) -> None:
    """Run one handler; report through ``results``; die with the supervisor.

    Two ways to notice the supervisor's death (SIGKILL included): the kernel's
    PR_SET_PDEATHSIG where the supervisor forked this process, and EOF on ``alive`` where a
    forkserver did. ``alive_send`` is the pipe's write end: a forked child inherits it and must
    close it, or it would hold its own pipe open and never see EOF.
    """
    alive_send.close()
    if os.getppid() == supervisor_pid:  # forked by the supervisor, not by a forkserver
        die_with_parent(signal.SIGKILL, parent_pid=supervisor_pid)

    def _watch_supervisor() -> None:
        # recv() returns EOF when the supervisor died (SIGKILL included): stop computing for a
        # job that someone else will redo.
        with contextlib.suppress(EOFError, OSError):
            alive.recv()
        os._exit(3)

    threading.Thread(target=_watch_supervisor, daemon=True).start()
    # The supervisor alone ends this process (kill, or the pipe above): a Ctrl-C or a SIGTERM
    # sent to the whole process group must not turn a job being handed back into a crash.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    # A forkserver's child starts with no logging set up; a forked one has it already.
    configure_logging(log_format=spec.settings.log_format, level=spec.settings.log_level)
    JOB_ID.set(spec.job_id)
    send_lock = threading.Lock()

    def send(message: tuple) -> None:
        with send_lock:
            results.send(message)

    context = JobContext(
        job_id=spec.job_id,
        kind=spec.kind,
        params=spec.params,
        inputs=spec.inputs,
        work_dir=Path(spec.work_dir),
        storage_root=Path(spec.storage_root),
        settings=spec.settings,
        dataset_id=spec.dataset_id,
        _progress=lambda fraction, stage: send(("progress", fraction, stage)),
        _should_stop=stop.is_set,
    )
    try:
        load_handler_modules(spec.settings)
        output = _resolve(spec.handler)(context)
        if stop.is_set():
            send(("cancelled", "cancelled"))
        else:
            send(("result", output if output is not None else {}))
    except JobCancelled as error:
        send(("cancelled", str(error) or "cancelled"))
    except Exception as error:
        if not stop.is_set():
            _send_error(send, spec.job_id, error)
        else:
            # A core that stops on should_stop may raise its own exception (InterruptedError).
            send(("cancelled", f"cancelled ({type(error).__name__}: {error})"))
    finally:
        results.close()


def storage_error(error: OSError) -> dict[str, Any]:
    """The job error of an I/O failure on the storage (read-only, full, ...), in the user's
    terms: ``storage: read-only file system``, never a server path."""
    reason = os.strerror(error.errno) if error.errno else str(error.strerror or error)
    return _error("storage_error", f"storage: {reason[:1].lower()}{reason[1:]}")


def _is_storage_error(error: BaseException) -> bool:
    return isinstance(error, OSError) and error.errno in _STORAGE_ERRNOS


def _send_error(send: Callable[[tuple], None], job_id: str, error: Exception) -> None:
    if _is_storage_error(error):
        logger.error("job %s: storage error", job_id, exc_info=error)
        send(("error", storage_error(error)))  # type: ignore[arg-type]
    elif isinstance(error, InputError):
        send(("error", _error(error.code, error.message, error.field)))
    elif isinstance(error, MemoryError):
        send(("error", _error("out_of_memory", "the job ran out of memory")))
    else:
        # The traceback goes to the log only; the job records the exception's first line.
        logger.error("job %s failed", job_id, exc_info=error)
        first_line = (str(error).strip().splitlines() or [""])[0][:_ERROR_MESSAGE_CHARS]
        message = f"unexpected {type(error).__name__}: {first_line}; the server log has the rest"
        send(("error", _error("job_failed", message)))


# Imported once by the forkserver, so every worker process and job process forked from it
# starts with the cores loaded and the kernels compiled (see the module).
FORKSERVER_PRELOAD = ["workers.forkserver_init"]


def forkserver_context() -> Any:
    """multiprocessing's forkserver (spawn where there is none), preloading the workers, and
    started: with SIGINT and SIGTERM blocked, a mask the forkserver inherits and lifts once it
    ignores them (workers.forkserver_init), so a signal to the whole process group (Ctrl-C, a
    service manager) while it starts cannot end it half-way and fail its owner's start-up."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        from multiprocessing import forkserver, resource_tracker

        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(FORKSERVER_PRELOAD)
        # The forkserver starts the resource tracker first, which unblocks both signals when
        # it has started: started before, it leaves the mask alone.
        resource_tracker.ensure_running()
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            forkserver.ensure_running()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)
        return context
    return multiprocessing.get_context("spawn")


def _noop() -> None:
    return None


def warm_up_forkserver() -> None:
    """Start the forkserver and wait until it has imported the workers (a first job would
    otherwise wait for that, under load for seconds)."""
    context = forkserver_context()
    process = context.Process(target=_noop, name="forkserver-warm-up")
    process.start()
    process.join()


def _job_process_context() -> Any:
    # A single-threaded supervisor (an embedded worker process) forks the child directly: it
    # inherits every imported module and starts in milliseconds. A threaded one (a dramatiq
    # worker process) must not fork -- another thread may hold a lock the child would inherit
    # locked -- and asks its forkserver, a clean single-threaded process, instead.
    if threading.active_count() == 1 and "fork" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("fork")
    return forkserver_context()


# ------------------------------------------------------------------------------ supervisor


def _session(settings: Settings) -> Session:
    from app.db import get_engine, session_factory

    return session_factory(get_engine(settings.database_url))()


def _handler_reference(handler: Handler) -> str:
    return f"{handler.__module__}:{handler.__qualname__}"


def execute_job(
    job_id: str,
    *,
    settings: Settings | None = None,
    claimed: bool = False,
    shutdown: Any = None,
) -> str:
    """Run job ``job_id`` to its end; returns its final status, or what happened instead.

    Idempotent: a finished job or one that another live worker keeps running is not run again
    ("skipped"); a job whose version already exists is recorded as succeeded without running.
    Unless ``claimed`` (the embedded pool claimed it already), the job is claimed here: a
    queued job, or a running one whose heartbeat is or goes stale (its worker died; see
    :func:`_claim_or_skip`).
    ``shutdown`` (an Event) hands the job back to the queue when set.
    """
    settings = settings or get_settings()
    load_handler_modules(settings)
    with job_context(job_id):
        started = time.monotonic()
        outcome = _execute(job_id, settings, claimed, shutdown)
        logger.info("job %s: %s after %.1f s", job_id, outcome, time.monotonic() - started)
        return outcome


def _execute(job_id: str, settings: Settings, claimed: bool, shutdown: Any) -> str:
    worker = jobs.worker_identity()
    with _session(settings) as session:
        if not claimed and not _claim_or_skip(session, job_id, worker, settings):
            return "skipped"
        job = session.get(Job, job_id, populate_existing=True)
        if job is None:
            return "missing"
        existing = ArtifactStore.version_for_job(session, job_id)
        if existing is not None:
            # Published by an earlier attempt that died before recording its result.
            jobs.finish_job(
                session=session,
                job_id=job_id,
                worker=worker,
                status="succeeded",
                result=version_result(existing, job),
            )
            return "succeeded"
        return _supervise(session, job, worker, settings, shutdown)


def _claim_or_skip(session: Session, job_id: str, worker: str, settings: Settings) -> bool:
    """Claim the job a message names, or say it needs nothing from us.

    A message can arrive twice: dramatiq redelivers the message of a worker whose Redis
    heartbeat expired, recovery re-sends a job whose job heartbeat went stale, the API re-sends
    queued jobs when it starts. Only one claim wins. A job another worker holds with a recent
    heartbeat (within three intervals: it is alive) is skipped -- if its worker dies later,
    recovery re-sends it. One whose heartbeat has stopped is watched until it finishes (skip)
    or goes stale (take it over), so a redelivered message finishes its job itself.
    """
    deadline = time.monotonic() + settings.stale_after_s + 3 * settings.heartbeat_interval_s
    alive_within = timedelta(seconds=3 * settings.heartbeat_interval_s)
    while True:
        job = session.get(Job, job_id, populate_existing=True)
        if job is None:
            logger.warning("job %s does not exist; message dropped", job_id)
            return False
        if job.finished:
            return False
        if jobs.claim_job(
            session=session,
            job_id=job_id,
            worker=worker,
            stale_before=jobs.stale_cutoff(settings),
        ):
            return True
        session.commit()
        holder_alive = job.heartbeat_at is not None and utcnow() - job.heartbeat_at < alive_within
        if job.status != "running" or holder_alive or time.monotonic() >= deadline:
            logger.info("job %s is %s elsewhere; message dropped", job_id, job.status)
            return False
        time.sleep(settings.heartbeat_interval_s)


def _supervise(session: Session, job: Job, worker: str, settings: Settings, shutdown: Any) -> str:
    job_id = job.id
    handler = JOB_HANDLERS.get(job.kind)
    if handler is None:
        jobs.finish_job(
            session=session,
            job_id=job_id,
            worker=worker,
            status="failed",
            error=_error(
                "unknown_job_kind",
                f"no handler for job kind {job.kind!r}; known: {', '.join(sorted(JOB_HANDLERS))}",
            ),
        )
        return "failed"
    store = ArtifactStore(settings.artifacts_dir)
    try:
        prepare = JOB_PREPARERS.get(job.kind)
        inputs = prepare(session, job) if prepare else {}
        session.commit()
    except InputError as error:
        jobs.finish_job(
            session=session,
            job_id=job_id,
            worker=worker,
            status="failed",
            error=_error(error.code, error.message, error.field),
        )
        return "failed"
    try:
        work_dir = store.staging_dir()
    except OSError as error:
        if not _is_storage_error(error):
            raise
        jobs.finish_job(
            session=session, job_id=job_id, worker=worker, status="failed",
            error=storage_error(error),
        )  # fmt: skip
        return "failed"
    context = _job_process_context()
    results_recv, results_send = context.Pipe(duplex=False)
    alive_recv, alive_send = context.Pipe(duplex=False)
    stop = context.Event()
    spec = _ChildSpec(
        handler=_handler_reference(handler),
        job_id=job_id,
        kind=job.kind,
        params=dict(job.params or {}),
        inputs=inputs,
        work_dir=str(work_dir),
        storage_root=str(store.root),
        settings=settings,
        dataset_id=job.dataset_id,
    )
    child = context.Process(
        target=_child_main,
        args=(spec, results_send, alive_recv, alive_send, stop, os.getpid()),
        name=f"job-{job_id}",
    )
    try:
        # Forking is instant; a forkserver under load may take a while: keep the row alive.
        with _keep_alive(settings, job_id, worker, enabled=context.get_start_method() != "fork"):
            child.start()
        results_send.close()
        alive_recv.close()
        outcome = _watch_child(
            session, job_id, worker, settings, child, results_recv, stop, shutdown
        )
        return _record_outcome(session, job_id, worker, store, outcome, settings)
    finally:
        if child.pid is not None:
            if child.is_alive():
                child.kill()
            child.join(5)
        alive_send.close()
        results_recv.close()
        try:
            if work_dir.exists():
                store.discard(work_dir)
        except OSError:
            # A read-only or failing storage: recovery removes it once the storage is back.
            logger.exception("job %s: could not remove its staging folder", job_id)


@contextlib.contextmanager
def _keep_alive(settings: Settings, job_id: str, worker: str, *, enabled: bool = True):  # type: ignore[no-untyped-def]
    """Heartbeat the job from a thread (own session) while the supervisor is busy elsewhere:
    publishing a large output can take longer than ``stale_after_s``."""
    if not enabled:
        yield
        return
    done = threading.Event()

    def beat() -> None:
        with _session(settings) as session:
            while not done.wait(settings.heartbeat_interval_s):
                try:
                    jobs.heartbeat(
                        session=session, job_id=job_id, worker=worker, progress=None, stage=None
                    )
                except Exception:
                    logger.exception("heartbeat of job %s failed", job_id)
                    session.rollback()

    thread = threading.Thread(target=beat, name=f"heartbeat-{job_id}", daemon=True)
    thread.start()
    try:
        yield
    finally:
        # Not joined: the thread may be waiting for a lock this thread's open transaction
        # holds (SQLite's write lock) until the caller commits or rolls back. Its last write
        # after that is a no-op (the job is no longer running under this worker, or it is
        # and the heartbeat is right).
        done.set()


# What a database outage raises (connection refused or lost, server shutting down).
DATABASE_UNREACHABLE = (OperationalError, InterfaceError)


def _backoff(failures: int, settings: Settings) -> float:
    """Seconds before retry ``failures`` (1, 2, ...): doubling from 0.25 s, at most one
    heartbeat interval (the row must not go stale for want of trying)."""
    return min(0.25 * 2 ** (failures - 1), settings.heartbeat_interval_s)


def _rollback_quietly(session: Session) -> None:
    with contextlib.suppress(Exception):
        session.rollback()


def _with_database_retry(settings: Settings, what: str, write: Callable[[], Any]) -> Any:
    """Run ``write`` (one transaction), retrying through a database outage for up to
    ``stale_after_s``; then the error stands (the job's message is retried by the broker, or
    recovery requeues the job)."""
    started = time.monotonic()
    failures = 0
    while True:
        try:
            return write()
        except DATABASE_UNREACHABLE as error:
            failures += 1
            if time.monotonic() - started >= settings.stale_after_s:
                raise
            logger.warning("%s failed (%s); retrying", what, error.orig)
            time.sleep(_backoff(failures, settings))


@dataclass
class _Outcome:
    kind: str  # result | error | cancelled | crashed | lost | released | abandoned
    payload: Any = None


def _watch_child(
    session: Session,
    job_id: str,
    worker: str,
    settings: Settings,
    child: Any,
    results: Any,
    stop: Any,
    shutdown: Any,
) -> _Outcome:
    progress: float | None = None
    stage: str | None = None
    last_written: tuple[float | None, str | None] = (None, None)
    next_heartbeat = 0.0
    last_write = 0.0
    kill_at: float | None = None
    final: _Outcome | None = None
    last_beat = time.monotonic()  # the claim or the previous heartbeat wrote it just now
    failures = 0
    while True:
        try:
            if results.poll(0.2):
                message = results.recv()
                if message[0] == "progress":
                    progress, stage = message[1], message[2]
                elif message[0] == "result":
                    final = _Outcome("result", message[1])
                elif message[0] == "error":
                    final = _Outcome("error", message[1])
                elif message[0] == "cancelled":
                    final = _Outcome("cancelled", message[1])
        except (EOFError, OSError):
            pass  # the child closed its end: it is exiting
        if final is not None or not child.is_alive():
            child.join(5)
            if final is None:
                # A message may have arrived just before the exit.
                while results.poll(0):
                    try:
                        message = results.recv()
                    except (EOFError, OSError):
                        break
                    if message[0] in ("result", "error", "cancelled"):
                        final = _Outcome(message[0], message[1])
            if final is None:
                if kill_at is not None:
                    return _Outcome("cancelled", "cancelled (stopped after the grace period)")
                code = child.exitcode
                how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                return _Outcome("crashed", how)
            if stop.is_set() and final.kind == "result":
                return _Outcome("cancelled", "cancelled")
            return final
        now = time.monotonic()
        # Heartbeat on schedule; report fresh progress sooner, but at most twice a second.
        changed = (progress, stage) != last_written
        if now >= next_heartbeat or (changed and now - last_write >= 0.5):
            try:
                owned, cancel = jobs.heartbeat(
                    session=session, job_id=job_id, worker=worker, progress=progress, stage=stage
                )
            except DATABASE_UNREACHABLE as error:
                # Keep computing through a database outage shorter than the stale window
                # (after it, recovery may have given the job to another worker): retry with
                # backoff, then give the job up; recovery requeues it once the database is back.
                _rollback_quietly(session)
                failures += 1
                if now - last_beat >= settings.stale_after_s:
                    logger.error("job %s: no heartbeat for %.0f s; giving it up", job_id,
                                 now - last_beat)  # fmt: skip
                    child.kill()
                    return _Outcome("abandoned")
                logger.warning("job %s: heartbeat failed (%s); retrying", job_id, error.orig)
                next_heartbeat = now + _backoff(failures, settings)
                last_write = now
                continue
            failures = 0
            last_beat = now
            last_written = (progress, stage)
            last_write = now
            next_heartbeat = now + settings.heartbeat_interval_s
            if not owned:
                child.kill()
                return _Outcome("lost")
            if cancel and not stop.is_set():
                stop.set()
                kill_at = now + settings.cancel_grace_s
        if shutdown is not None and shutdown.is_set():
            child.kill()
            return _Outcome("released")
        if kill_at is not None and now >= kill_at and child.is_alive():
            child.kill()


def _record_outcome(
    session: Session,
    job_id: str,
    worker: str,
    store: ArtifactStore,
    outcome: _Outcome,
    settings: Settings,
) -> str:
    def finish(status: str, error: dict[str, Any]) -> bool:
        def write() -> bool:
            _rollback_quietly(session)
            return jobs.finish_job(
                session=session, job_id=job_id, worker=worker, status=status, error=error
            )

        return bool(_with_database_retry(settings, f"recording the end of job {job_id}", write))

    if outcome.kind == "lost":
        logger.warning("job %s was taken over by another worker; dropping this run", job_id)
        return "lost"
    if outcome.kind == "abandoned":
        return "abandoned"
    if outcome.kind == "released":
        released = jobs.release_job(session=session, job_id=job_id, worker=worker)
        if released and settings.queue_url is not None:
            # This message is acknowledged when we return: send the job again.
            get_queue(settings).enqueue(job_id)
        return "released"
    if outcome.kind == "cancelled":
        finish("cancelled", _error("cancelled", str(outcome.payload)))
        return "cancelled"
    if outcome.kind == "crashed":
        finish("failed", _error("job_crashed", f"the job's process died ({outcome.payload})"))
        return "failed"
    if outcome.kind == "error":
        finish("failed", outcome.payload)
        return "failed"
    job = session.get(Job, job_id, populate_existing=True)
    assert job is not None
    # End the read transaction: on SQLite it holds the write lock (BEGIN IMMEDIATE) while the
    # finalizer checksums and fsyncs the output.
    session.commit()
    finalize = JOB_FINALIZERS.get(job.kind)
    try:
        with _keep_alive(settings, job_id, worker, enabled=finalize is not None):
            result = finalize(session, job, store, outcome.payload) if finalize else outcome.payload
            # The published version (if any) and the job's end commit together, or neither.
            done = jobs.finish_job(
                session=session,
                job_id=job_id,
                worker=worker,
                status="succeeded",
                result=result,
                commit=False,
            )
            if done:
                session.commit()
            else:
                session.rollback()
        if done and result and "version" in result:
            _prune_versions(session, store, str(result["database"]), settings)
        return "succeeded" if done else "lost"
    except InputError as error:
        session.rollback()
        finish("failed", _error(error.code, error.message, error.field))
        return "failed"
    except OSError as error:
        # The storage refused the output (read-only, full): that is the job's end, not a
        # worker's death, and the user reads the reason.
        if not _is_storage_error(error):
            raise
        logger.error("job %s: publishing failed", job_id, exc_info=error)
        session.rollback()
        finish("failed", storage_error(error))
        return "failed"
    except IntegrityError:
        # UNIQUE(job_id): another attempt of this job published first; its version stands.
        session.rollback()
        existing = ArtifactStore.version_for_job(session, job_id)
        if existing is None:
            raise
        done = jobs.finish_job(
            session=session,
            job_id=job_id,
            worker=worker,
            status="succeeded",
            result=version_result(existing, job),
        )
        return "succeeded" if done else "lost"


def _prune_versions(session: Session, store: ArtifactStore, name: str, settings: Settings) -> None:
    """KEEP_VERSIONS after a publish; a failure is logged, the published job stays succeeded
    (the next publish prunes again)."""
    from app.services.deletion import prune_versions

    try:
        prune_versions(session=session, store=store, name=name, keep=settings.keep_versions)
    except Exception:
        session.rollback()
        logger.exception("could not prune old versions of %r", name)


def version_result(version: Version, job: Job) -> dict[str, Any]:
    """A reduction job's ``result``: where its version is and the core's statistics."""
    return {
        "database": version.name,
        "version": version.version,
        "checksum": version.checksum,
        "size_bytes": version.size_bytes,
        "statistics": version.statistics,
    }


# ------------------------------------------------------------------------------ index


def _prepare_index(session: Session, job: Job) -> dict[str, Any]:
    dataset = session.get(Dataset, job.dataset_id) if job.dataset_id else None
    if dataset is None:
        raise InputError(f"dataset {job.dataset_id} does not exist", field="dataset_id")
    return {"storage_path": dataset.storage_path}


def run_index(ctx: JobContext) -> dict[str, Any]:
    """Build the dataset's full localization database (helper C's build_database)."""
    from app.core.database import IndexConfig, LocalizationDatabase, build_database

    root = Path(ctx.inputs["storage_path"])
    image_dirs = [root / d for d in ctx.params.get("image_dirs", [])]
    model_path = ctx.params.get("model_path")
    config_fields = dict(ctx.params.get("config") or {})
    config_fields.setdefault("max_pixels", ctx.settings.max_image_pixels)
    output = ctx.work_dir / "database"
    build_database(
        image_dirs,
        output,
        model_path=root / model_path if model_path else None,
        locations=ctx.params.get("locations") or None,
        config=IndexConfig(**config_fields),
        should_stop=ctx.should_stop,
        progress=ctx.progress,
    )
    if ctx.should_stop():
        raise JobCancelled("cancelled")
    stats = LocalizationDatabase.open(output).stats()
    return {"output": str(output), "stats": stats}


def _finalize_index(
    session: Session, job: Job, store: ArtifactStore, output: dict[str, Any]
) -> dict[str, Any]:
    dataset = session.get(Dataset, job.dataset_id)
    if dataset is None:
        raise InputError(f"dataset {job.dataset_id} was deleted", field="dataset_id")
    final = store.dataset_dir(dataset.id) / "database"
    if final.exists():
        store.discard(final)  # an earlier attempt's database, never referenced by a commit
    final.parent.mkdir(parents=True, exist_ok=True)
    os.rename(output["output"], final)
    stats = output["stats"]
    dataset.database_path = str(final)
    dataset.images = int(stats.get("images", 0))
    dataset.points = int(stats.get("points", 0) or 0)
    if not dataset.places:
        dataset.places = [{"name": name, "images": None} for name in stats.get("places", [])]
    return {"dataset_id": dataset.id, "database_path": str(final), "stats": stats}


# ------------------------------------------------------------------------------ reduction


def _prepare_reduction(session: Session, job: Job) -> dict[str, Any]:
    dataset = session.get(Dataset, job.dataset_id) if job.dataset_id else None
    if dataset is None:
        raise InputError(f"dataset {job.dataset_id} does not exist", field="dataset_id")
    if dataset.status != "succeeded" or not dataset.database_path:
        raise InputError(
            f"dataset {dataset.id} is {dataset.status}, not indexed: reduce it once its index "
            "job succeeded",
            field="dataset_id",
            code="dataset_not_ready",
        )
    return {"source": dataset.database_path}


def run_reduction(ctx: JobContext) -> dict[str, Any]:
    """Reduce the dataset's database (keyframes / points / both) into the work directory."""
    from app.core.reduce import reduce_database

    output = ctx.work_dir / "database"
    statistics = reduce_database(
        Path(ctx.inputs["source"]),
        output,
        kind=ctx.params["kind"],
        method=ctx.params.get("method", "greedy"),
        params=dict(ctx.params.get("params") or {}),
        should_stop=ctx.should_stop,
        progress=ctx.progress,
    )
    return {"output": str(output), "statistics": statistics}


def _finalize_reduction(
    session: Session, job: Job, store: ArtifactStore, output: dict[str, Any]
) -> dict[str, Any]:
    from app.services.ownership import job_owner, require_publisher

    params = job.params
    # Checked again here: the database may have been created by another key since the request.
    require_publisher(
        session=session, name=params["database"], caller=job_owner(session, job.owner_key_id)
    )
    version = store.publish_version(
        session=session,
        name=params["database"],
        staging=Path(output["output"]),
        manifest={
            "dataset_id": job.dataset_id,
            "kind": params["kind"],
            "method": params.get("method", "greedy"),
            "params": dict(params.get("params") or {}),
            "statistics": output["statistics"],
        },
        job_id=job.id,
        commit=False,
        owner_key_id=job.owner_key_id,
    )
    return version_result(version, job)


register_job_kind("index", run_index, prepare=_prepare_index, finalize=_finalize_index)
register_job_kind(
    "reduction", run_reduction, prepare=_prepare_reduction, finalize=_finalize_reduction
)

register_job_kind(EVALUATION_KIND, run_evaluation)
