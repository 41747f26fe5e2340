"""Log output of every slimloc process: one JSON object a line, or plain text in a terminal.

``LOG_FORMAT`` chooses: ``json``, ``text`` or ``auto`` (the default: text when stderr is a
terminal, JSON otherwise, e.g. under a container runtime or a service manager); ``LOG_LEVEL``
the threshold. A JSON line holds ``time`` (UTC, ISO 8601, milliseconds), ``level``,
``logger``, ``message``, ``process``, and when known ``request_id`` (the request being served:
its ``X-Request-ID``, see :mod:`app.api.observability`) and ``job_id`` (the job a worker is
running), and ``exception`` (the traceback) for a record logged with one. uvicorn's loggers
(``uvicorn.error``, ``uvicorn.access``) go through the same handler.

The ids travel in context variables, which follow a request into the thread that runs its
endpoint and a job through its supervisor; :func:`configure_logging` is called by each
process that logs (``slimloc serve``, the embedded worker processes, ``slimloc worker`` and its
consumers, a job's own process).
"""

from __future__ import annotations

import json
import logging
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from datetime import UTC, datetime
from typing import Any, TextIO

REQUEST_ID: ContextVar[str | None] = ContextVar("slimloc_request_id", default=None)
JOB_ID: ContextVar[str | None] = ContextVar("slimloc_job_id", default=None)

LOG_FORMATS = ("auto", "json", "text")
_UVICORN_LOGGERS = ("uvicorn", "uvicorn.error", "uvicorn.access", "uvicorn.asgi")
# Loggers whose INFO records are noise at every start (alembic lists its plugins).
_QUIET_LOGGERS = ("alembic.runtime.plugins",)
TEXT_FORMAT = "%(asctime)s %(levelname)s %(name)s [%(process)d]%(ids)s %(message)s"


class ContextFilter(logging.Filter):
    """Adds ``request_id`` and ``job_id`` (None when unknown) and ``ids`` (both, for text)."""

    def filter(self, record: logging.LogRecord) -> bool:
        record.request_id = REQUEST_ID.get()
        record.job_id = JOB_ID.get()
        parts = [f"request={record.request_id}"] if record.request_id else []
        if record.job_id:
            parts.append(f"job={record.job_id}")
        record.ids = f" [{' '.join(parts)}]" if parts else ""
        return True


class JsonFormatter(logging.Formatter):
    """One JSON object per record, on one line."""

    def format(self, record: logging.LogRecord) -> str:
        stamp = datetime.fromtimestamp(record.created, tz=UTC)
        entry: dict[str, Any] = {
            "time": stamp.isoformat(timespec="milliseconds").replace("+00:00", "Z"),
            "level": record.levelname,
            "logger": record.name,
            "message": record.getMessage(),
            "process": record.process,
        }
        for key in ("request_id", "job_id"):
            value = getattr(record, key, None)
            if value:
                entry[key] = value
        if record.exc_info:
            entry["exception"] = self.formatException(record.exc_info)
        elif record.exc_text:
            entry["exception"] = record.exc_text
        return json.dumps(entry, ensure_ascii=False, default=str)


def resolve_format(log_format: str, stream: TextIO) -> str:
    """``json`` or ``text`` for ``log_format`` (``auto``: text on a terminal)."""
    if log_format not in LOG_FORMATS:
        raise ValueError(f"LOG_FORMAT must be one of {', '.join(LOG_FORMATS)}, not {log_format!r}")
    if log_format != "auto":
        return log_format
    isatty = getattr(stream, "isatty", None)
    return "text" if isatty is not None and isatty() else "json"


def configure_logging(
    *, log_format: str = "auto", level: str = "INFO", stream: TextIO | None = None
) -> str:
    """Send every record of this process (uvicorn's included) to one handler on ``stream``
    (stderr) in ``log_format``; replaces the handlers set before. Returns the format used."""
    stream = stream if stream is not None else sys.stderr
    chosen = resolve_format(log_format, stream)
    handler = logging.StreamHandler(stream)
    handler.addFilter(ContextFilter())
    handler.setFormatter(JsonFormatter() if chosen == "json" else logging.Formatter(TEXT_FORMAT))
    root = logging.getLogger()
    for old in list(root.handlers):
        root.removeHandler(old)
    root.addHandler(handler)
    root.setLevel(level.upper())
    for name in _UVICORN_LOGGERS:
        uvicorn_logger = logging.getLogger(name)
        uvicorn_logger.handlers.clear()
        uvicorn_logger.propagate = True
    for name in _QUIET_LOGGERS:
        logging.getLogger(name).setLevel(logging.WARNING)
    logging.captureWarnings(True)  # warnings.warn() as records too, not bare stderr lines
    return chosen


@contextmanager
def job_context(job_id: str) -> Iterator[None]:
    """Records logged inside carry ``job_id``."""
    token = JOB_ID.set(job_id)
    try:
        yield
    finally:
        JOB_ID.reset(token)
