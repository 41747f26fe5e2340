"""The one error type the cores raise for input a user can fix.

The CLI turns it into one line on stderr and exit code 2; the API into a 4xx response
``{"error": {"code", "message", "field"}}``.
"""

from __future__ import annotations

import re

# An absolute POSIX path of two or more components (a server's file, a source file).
_ABSOLUTE_PATH = re.compile(r"(?<![\w.~:/-])(?:/[\w.@+~-]+){2,}/?")
_SOURCE_LINE = re.compile(r'\s*File "[^"]*", line \d+.*')


class InputError(ValueError):
    """Bad input: ``field`` names what was wrong (a CLI option, an API field or a file path)."""

    def __init__(self, message: str, *, field: str | None = None, code: str = "invalid_input"):
        super().__init__(message)
        self.message = message
        self.field = field
        self.code = code

    def __str__(self) -> str:
        return f"{self.field}: {self.message}" if self.field else self.message


def redact_paths(message: str) -> str:
    """``message`` without server paths: every absolute path becomes its last component
    (``/srv/data/artifacts/datasets/1f/database/graph.npz`` -> ``graph.npz``) and traceback
    lines (``File "...", line N``) are dropped. For what a job records, which users read."""
    kept = [line for line in message.splitlines() if not _SOURCE_LINE.fullmatch(line)]
    text = "\n".join(kept)
    return _ABSOLUTE_PATH.sub(lambda match: match.group(0).rstrip("/").rsplit("/", 1)[-1], text)
