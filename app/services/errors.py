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


class UnauthorizedError(InputError):
    """No API key, or one that is unknown or revoked (HTTP 401)."""

    def __init__(self, message: str, *, field: str | None = "Authorization"):
        super().__init__(message, field=field, code="unauthorized")


class ForbiddenError(InputError):
    """A valid key whose scope or ownership does not allow the request (HTTP 403)."""

    def __init__(self, message: str, *, field: str | None = None):
        super().__init__(message, field=field, code="forbidden")


class LimitError(InputError):
    """A per-key limit (QUOTA_BYTES: 413; QUOTA_JOBS, LOCALIZE_RATE: 429). ``retry_after`` is
    the seconds after which the request may succeed (the ``Retry-After`` header); None where
    waiting alone frees nothing (stored bytes go down only when something is deleted)."""

    def __init__(
        self, message: str, *, code: str, retry_after: int | None, field: str | None = None
    ) -> None:
        super().__init__(message, field=field, code=code)
        self.retry_after = retry_after
