"""The one error type the cores raise for input a user can fix.

The CLI turns it into one line on stderr and exit code 2; the API into a 4xx response
``{"error": {"code", "message", "field"}}``.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input: ``field`` names what was wrong (a CLI option, an API field or a file path)."""

    def __init__(self, message: str, *, field: str | None = None, code: str = "invalid_input"):
        super().__init__(message)
        self.message = message
        self.field = field
        self.code = code

    def __str__(self) -> str:
        return f"{self.field}: {self.message}" if self.field else self.message
