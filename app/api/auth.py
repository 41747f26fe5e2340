"""Authentication and scopes: ``Authorization: Bearer <key>`` on every operation but /healthz
and /readyz.

An operation states the scope it needs by its caller dependency (``ReadCaller``,
``WriteCaller``, ``LocalizeCaller``); ownership is checked by the service, which receives the
:class:`~app.services.keys.Caller`. The dependency uses FastAPI's ``HTTPBearer``, so every
operation that has one carries ``security: [{"bearer": []}]`` in the spec and a generated
client sends the key; :func:`install_auth` adds the 401 and 403 answers to those operations.

With ``AUTH=off`` every request is an admin without a key (and owns nothing).
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Depends, FastAPI, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from app.api.deps import DatabaseSlotDep, ReadSessionDep
from app.api.errors import error_responses
from app.services.errors import ForbiddenError, UnauthorizedError
from app.services.keys import ANONYMOUS_ADMIN, Caller, authenticate
from app.services.quotas import LocalizeRateLimiter

bearer = HTTPBearer(
    auto_error=False,
    scheme_name="bearer",
    description="An API key (`slimloc keys create --scope read|write|admin --name NAME`).",
)
CredentialsDep = Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]

# Operations that may answer a per-key limit besides their own errors.
_LIMITED_OPERATIONS = {
    "create_dataset": (413, 429),
    "create_reduction": (413, 429),
    "create_evaluation": (429,),
    "localize": (429,),
}


def authorize(
    request: Request,
    credentials: HTTPAuthorizationCredentials | None,
    scope: str,
    session: Session | None = None,
) -> Caller:
    """The caller of ``credentials`` if its key allows ``scope``, looked up in ``session`` (the
    request's own read session: one transaction and one connection for the key check and the
    endpoint's reads) or, without one, in a short read session of its own."""
    if request.app.state.settings.auth == "off":
        return ANONYMOUS_ADMIN
    if credentials is None:
        raise UnauthorizedError(
            "this operation needs an API key: send the header 'Authorization: Bearer <key>'"
        )
    if session is not None:
        caller = authenticate(session=session, token=credentials.credentials)
    else:
        # A write operation's session would begin its transaction (SQLite: BEGIN IMMEDIATE,
        # the write lock) with the key check, and hold it through an upload: the check gets a
        # read-only session of its own, ended at once.
        with request.app.state.read_session_factory() as own_session:
            caller = authenticate(session=own_session, token=credentials.credentials)
    if caller is None:
        raise UnauthorizedError("the API key is unknown or revoked")
    if not caller.allows(scope):
        raise ForbiddenError(
            f"this operation needs a {scope} key; this key's scope is {caller.scope}",
            field="Authorization",
        )
    return caller


# The key check reads the database: it runs inside the request's database slot (a request
# holds one slot, whichever of its dependencies takes it first). Read operations check the key
# in their own read session (FastAPI solves ``ReadSessionDep`` once per request, so the
# endpoint gets the same session): a request then costs one connection checkout and one
# transaction, not two.


def require_read(request: Request, credentials: CredentialsDep, session: ReadSessionDep) -> Caller:
    return authorize(request, credentials, "read", session)


def require_write(request: Request, credentials: CredentialsDep, _slot: DatabaseSlotDep) -> Caller:
    return authorize(request, credentials, "write")


def require_localize(
    request: Request, credentials: CredentialsDep, session: ReadSessionDep
) -> Caller:
    """A read key with a token left in its LOCALIZE_RATE bucket."""
    caller = authorize(request, credentials, "read", session)
    request.app.state.localize_limiter.take(caller)
    return caller


ReadCaller = Annotated[Caller, Depends(require_read)]
WriteCaller = Annotated[Caller, Depends(require_write)]
LocalizeCaller = Annotated[Caller, Depends(require_localize)]


def _document_security(schema: dict[str, Any]) -> dict[str, Any]:
    for path in schema.get("paths", {}).values():
        for operation in path.values():
            if not isinstance(operation, dict) or not operation.get("security"):
                continue
            statuses = (401, 403, *_LIMITED_OPERATIONS.get(operation.get("operationId", ""), ()))
            documented = error_responses(*statuses)
            responses = operation.setdefault("responses", {})
            for status, entry in documented.items():
                if str(status) in responses:
                    continue
                responses[str(status)] = {
                    "description": entry["description"],
                    "content": {
                        "application/json": {
                            "schema": {"$ref": "#/components/schemas/ErrorResponse"},
                            "example": entry["content"]["application/json"]["example"],
                        }
                    },
                    **({"headers": entry["headers"]} if "headers" in entry else {}),
                }
    return schema


def install_auth(application: FastAPI) -> None:
    """The per-process LOCALIZE_RATE buckets, and 401/403 (and limits) in the spec."""
    application.state.localize_limiter = LocalizeRateLimiter(
        application.state.settings.localize_rate
    )
    generate = application.openapi

    def openapi() -> dict[str, Any]:
        if application.openapi_schema is None:
            application.openapi_schema = _document_security(generate())
        return application.openapi_schema

    application.openapi = openapi  # type: ignore[method-assign]
