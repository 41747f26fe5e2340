"""Log lines: one JSON object each (or text in a terminal), with the request id and job id.

The live side (a real `slimloc serve` writing JSON with ids from its API process and its
worker processes) is checked in tests/api/test_metrics.py; here are the pieces.
"""

from __future__ import annotations

import io
import json
import logging
import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError

from app.config import Settings
from app.logs import configure_logging, job_context, resolve_format
from app.main import create_app
from tests.api.conftest import make_settings


@pytest.fixture
def restore_logging() -> Iterator[None]:
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    uvicorn = {name: logging.getLogger(name) for name in ("uvicorn", "uvicorn.access")}
    saved = {name: (list(lg.handlers), lg.propagate) for name, lg in uvicorn.items()}
    yield
    for handler in list(root.handlers):
        root.removeHandler(handler)
    for handler in handlers:
        root.addHandler(handler)
    root.setLevel(level)
    for name, (old, propagate) in saved.items():
        uvicorn[name].handlers[:] = old
        uvicorn[name].propagate = propagate
    logging.captureWarnings(False)


def _records(stream: io.StringIO) -> list[dict]:
    lines = stream.getvalue().splitlines()
    return [json.loads(line) for line in lines]


def test_json_lines_carry_time_level_logger_message_and_ids(restore_logging: None) -> None:
    stream = io.StringIO()
    assert configure_logging(log_format="json", stream=stream) == "json"
    logger = logging.getLogger("slimloc.test")
    logger.info("plain")
    with job_context("job-42"):
        logger.warning("two\nlines")
        try:
            raise ValueError("boom")
        except ValueError:
            logger.exception("failed")
    logging.getLogger("uvicorn.access").info('127.0.0.1 - "GET / HTTP/1.1" 200')
    plain, warned, failed, access = _records(stream)  # one line each, newlines escaped
    assert set(plain) == {"time", "level", "logger", "message", "process"}
    assert plain["level"] == "INFO" and plain["logger"] == "slimloc.test"
    assert plain["time"].endswith("Z") and "T" in plain["time"]
    assert plain["process"] == os.getpid()
    assert warned["message"] == "two\nlines" and warned["job_id"] == "job-42"
    assert "ValueError: boom" in failed["exception"] and failed["job_id"] == "job-42"
    assert access["logger"] == "uvicorn.access" and "job_id" not in access


def test_text_in_a_terminal_json_elsewhere(restore_logging: None) -> None:
    primary, secondary = os.openpty()
    with open(secondary, "w") as terminal:
        assert resolve_format("auto", terminal) == "text"
    os.close(primary)
    assert resolve_format("auto", io.StringIO()) == "json"
    assert resolve_format("text", io.StringIO()) == "text"
    with pytest.raises(ValueError, match="LOG_FORMAT"):
        resolve_format("xml", io.StringIO())
    with pytest.raises(ValidationError, match="log_format"):
        Settings(log_format="xml")  # type: ignore[arg-type]
    stream = io.StringIO()
    configure_logging(log_format="text", stream=stream)
    with job_context("job-7"):
        logging.getLogger("slimloc.test").warning("hello")
    line = stream.getvalue().strip()
    assert line.endswith("[job=job-7] hello") and " WARNING slimloc.test " in line


def test_request_id_taken_or_made_returned_and_logged(
    restore_logging: None, tmp_path: Path
) -> None:
    settings = make_settings(tmp_path, f"sqlite:///{tmp_path / 'slimloc.db'}", workers=0)
    application = create_app(settings)

    def noisy() -> dict:
        logging.getLogger("slimloc.test").warning("inside the request")
        return {}

    application.add_api_route("/test-noisy", noisy)  # sync: runs in a worker thread
    stream = io.StringIO()
    with TestClient(application) as client:
        configure_logging(log_format="json", stream=stream)
        given = client.get("/test-noisy", headers={"X-Request-ID": "abc.DEF-123:4_5"})
        made = client.get("/test-noisy", headers={"X-Request-ID": "bad id;" * 30})
        missing = client.get("/healthz")
    assert given.headers["X-Request-ID"] == "abc.DEF-123:4_5"
    for response in (made, missing):
        assert len(response.headers["X-Request-ID"]) == 32  # a new uuid4 hex
    assert made.headers["X-Request-ID"] != missing.headers["X-Request-ID"]
    inside = [r for r in _records(stream) if r["message"] == "inside the request"]
    assert [r["request_id"] for r in inside] == [
        "abc.DEF-123:4_5",
        made.headers["X-Request-ID"],
    ]
