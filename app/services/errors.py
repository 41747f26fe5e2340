"""Typed errors of the service layer.

They are :class:`~app.core.errors.InputError` subclasses (the user can act on them, and the CLI
prints them as one line); the API's one error handler turns each ``code`` into its HTTP status.
"""

from __future__ import annotations

from app.core.errors import InputError


class NotFoundError(InputError):
    """A referenced resource (dataset, job, database, version) does not exist."""

    def __init__(self, message: str, *, field: str | None = None, code: str = "not_found"):
        super().__init__(message, field=field, code=code)


class ConflictError(InputError):
    """The request is valid but the resource is not in a state that allows it."""

    def __init__(self, message: str, *, field: str | None = None, code: str = "conflict"):
        super().__init__(message, field=field, code=code)
