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

from app.api.deps import DatabaseSlotDep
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
    request: Request, credentials: HTTPAuthorizationCredentials | None, scope: str
) -> Caller:
    """The caller of ``request``, holding at least ``scope``; 401 or 403 otherwise."""
    if request.app.state.settings.auth == "off":
        return ANONYMOUS_ADMIN
    if credentials is None:
        raise UnauthorizedError(
            "this operation needs an API key: send the header 'Authorization: Bearer <key>'"
        )
    # A short read-only session of its own (no write lock on SQLite: a key check never waits
    # behind a writer), ended at once, whatever the operation does next.
    with request.app.state.read_session_factory() as session:
        caller = authenticate(session=session, token=credentials.credentials)
    if caller is None:
        raise UnauthorizedError("the API key is unknown or revoked")
    if not caller.allows(scope):
        raise ForbiddenError(
            f"this operation needs a {scope} key; this key's scope is {caller.scope}",
            field="Authorization",
        )
    return caller


# The key check reads the database: it runs inside the request's database slot (a request
# holds one slot, whichever of its dependencies takes it first).


def require_read(request: Request, credentials: CredentialsDep, _slot: DatabaseSlotDep) -> Caller:
    return authorize(request, credentials, "read")


def require_write(request: Request, credentials: CredentialsDep, _slot: DatabaseSlotDep) -> Caller:
    return authorize(request, credentials, "write")


def require_localize(
    request: Request, credentials: CredentialsDep, _slot: DatabaseSlotDep
) -> Caller:
    """A read key with a token left in its LOCALIZE_RATE bucket."""
    caller = authorize(request, credentials, "read")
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
