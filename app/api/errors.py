"""The one error convention of the API: every error body is
``{"error": {"code", "message", "field"}}``.

Handlers for the service layer's :class:`InputError` (and its typed subclasses), for request
validation errors, for HTTP errors raised by the framework (unknown route, body too large) and
for a database that cannot be reached (503 ``database_unavailable``, with ``Retry-After``) are
installed by :func:`install_error_handlers`; :func:`error_responses` documents them in the
OpenAPI spec of each operation.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from sqlalchemy import exc as sql_errors
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import compile_path

from app.core.errors import InputError
from app.services.errors import ConflictError, LimitError, NotFoundError
from schemas import ErrorResponse

logger = logging.getLogger(__name__)

# Error codes whose HTTP status is not the default 422 (valid JSON, invalid content).
STATUS_BY_CODE: dict[str, int] = {
    "unauthorized": 401,
    "forbidden": 403,
    "quota_bytes_exceeded": 413,
    "quota_jobs_exceeded": 429,
    "localize_rate_exceeded": 429,
    "not_found": 404,
    "conflict": 409,
    "dataset_not_ready": 409,
    "job_finished": 409,
    "payload_too_large": 413,
    "archive_too_large": 413,
    "unsupported_media_type": 415,
}
CODE_BY_STATUS: dict[int, str] = {
    401: "unauthorized",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    409: "conflict",
    413: "payload_too_large",
    415: "unsupported_media_type",
    422: "invalid_input",
    503: "unavailable",
}
_LOCATIONS = ("body", "query", "path", "header", "cookie")
_HTTP_METHODS = frozenset({"get", "put", "post", "delete", "options", "head", "patch", "trace"})
# Seconds a client should wait before retrying while the database is unavailable.
DATABASE_RETRY_AFTER_S = 5


def status_for(error: InputError) -> int:
    if error.code in STATUS_BY_CODE:
        return STATUS_BY_CODE[error.code]
    if isinstance(error, NotFoundError):
        return 404
    if isinstance(error, ConflictError):
        return 409
    return 422


def error_body(code: str, message: str, field: str | None = None) -> dict[str, Any]:
    return {"error": {"code": code, "message": message, "field": field}}


def _field_of(location: Sequence[Any]) -> str | None:
    parts = list(location)
    if parts and parts[0] in _LOCATIONS:
        parts = parts[1:]
    return ".".join(str(part) for part in parts) or None


async def _input_error(_request: Request, error: Exception) -> JSONResponse:
    assert isinstance(error, InputError)
    headers = None
    if isinstance(error, LimitError) and error.retry_after is not None:
        headers = {"Retry-After": str(error.retry_after)}
    elif error.code == "unauthorized":
        headers = {"WWW-Authenticate": "Bearer"}
    return JSONResponse(
        error_body(error.code, error.message, error.field),
        status_code=status_for(error),
        headers=headers,
    )


async def _validation_error(_request: Request, error: Exception) -> JSONResponse:
    assert isinstance(error, RequestValidationError)
    problems = list(error.errors())
    if any(problem.get("type") == "json_invalid" for problem in problems):
        return JSONResponse(
            error_body("invalid_json", "the request body is not valid JSON"), status_code=422
        )
    messages = []
    for problem in problems:
        field = _field_of(problem.get("loc", ()))
        text = str(problem.get("msg", "invalid value"))
        if problem.get("type") == "extra_forbidden":
            text = "unknown field (not accepted here)"
        elif problem.get("type") == "missing":
            text = "required field is missing"
        messages.append(f"{field}: {text}" if field else text)
    first = _field_of(problems[0].get("loc", ())) if problems else None
    return JSONResponse(
        error_body("invalid_input", "; ".join(messages) or "invalid request", first),
        status_code=422,
    )


def allowed_methods(request: Request) -> list[str]:
    """Every method the spec lists for ``request``'s path, and OPTIONS (Starlette's 405 names
    only those of the first route that matches the path, e.g. POST without GET for
    /reductions). Read from the app's OpenAPI document, so the Allow header and the spec agree."""
    methods: set[str] = set()
    for template, operations in request.app.openapi().get("paths", {}).items():
        regex, _format, _convertors = compile_path(template)
        if regex.match(request.url.path):
            methods |= {method.upper() for method in operations if method in _HTTP_METHODS}
    return sorted(methods | {"OPTIONS"}) if methods else []


async def _http_error(request: Request, error: Exception) -> Response:
    assert isinstance(error, StarletteHTTPException)
    headers = dict(getattr(error, "headers", None) or {})
    if error.status_code == 405:
        # Paths outside the spec (/docs) keep the router's own Allow header.
        allow = ", ".join(allowed_methods(request)) or headers.get("Allow", "")
        headers["Allow"] = allow
        if request.method == "OPTIONS":
            # OPTIONS describes the path (RFC 9110, 9.3.7): its methods, no body.
            return Response(status_code=204, headers={"Allow": allow})
    if error.status_code == 400:
        # A body that cannot be parsed (malformed multipart, JSON that is not UTF-8) is invalid
        # input like JSON that does not parse: 422, the status every operation documents.
        return JSONResponse(
            error_body("invalid_body", f"the request body cannot be parsed: {error.detail}"),
            status_code=422,
        )
    code = CODE_BY_STATUS.get(error.status_code, "http_error")
    message = str(error.detail) if error.detail else code.replace("_", " ")
    return JSONResponse(
        error_body(code, message), status_code=error.status_code, headers=headers or None
    )


def database_unavailable(error: Exception) -> bool:
    """Whether ``error`` means the database cannot serve now (down, unreachable, connection
    lost, pool exhausted, SQLite locked past its busy timeout) rather than a bug: the
    DBAPI's OperationalError/InterfaceError, a connection it invalidated, a pool timeout."""
    unavailable = sql_errors.OperationalError | sql_errors.InterfaceError | sql_errors.TimeoutError
    if isinstance(error, unavailable):
        return True
    return isinstance(error, sql_errors.DBAPIError) and error.connection_invalidated


async def _database_error(request: Request, error: Exception) -> JSONResponse:
    if not database_unavailable(error):
        return await _unexpected_error(request, error)
    # The driver's message may name hosts and files: it goes to the log, not to the client.
    logger.warning("database unavailable on %s %s: %s", request.method, request.url.path, error)
    return JSONResponse(
        error_body(
            "database_unavailable",
            "the database is unavailable; retry after a few seconds",
        ),
        status_code=503,
        headers={"Retry-After": str(DATABASE_RETRY_AFTER_S)},
    )


async def _unexpected_error(request: Request, error: Exception) -> JSONResponse:
    logger.exception("unhandled error on %s %s", request.method, request.url.path, exc_info=error)
    return JSONResponse(
        error_body("internal_error", "internal server error; the log has the details"),
        status_code=500,
    )


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(InputError, _input_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(sql_errors.SQLAlchemyError, _database_error)
    app.add_exception_handler(Exception, _unexpected_error)


# --------------------------------------------------------------------------- OpenAPI docs

_ERROR_DOCS: dict[int, tuple[str, str, str, str | None]] = {
    401: (
        "No API key, or an unknown or revoked one (send `Authorization: Bearer <key>`)",
        "unauthorized",
        "this operation needs an API key: send the header 'Authorization: Bearer <key>'",
        "Authorization",
    ),
    403: (
        "The key's scope or ownership does not allow this",
        "forbidden",
        "this operation needs a write key; this key's scope is read",
        "Authorization",
    ),
    404: ("Not found", "not_found", "", None),
    409: ("Conflict with the resource's state", "conflict", "", None),
    413: (
        "Request body or archive content too large",
        "payload_too_large",
        "the request body is over the limit of 2148532224 bytes (MAX_UPLOAD_BYTES)",
        None,
    ),
    429: (
        "A per-key limit (QUOTA_JOBS, LOCALIZE_RATE); `Retry-After` says when to try again",
        "localize_rate_exceeded",
        "this key is over LOCALIZE_RATE = 2 queries per second; retry after 1 s",
        None,
    ),
    422: ("Invalid input (names the field)", "invalid_input", "", None),
    500: (
        "Unexpected server error (logged)",
        "internal_error",
        "internal server error; the log has the details",
        None,
    ),
    503: (
        "The database is unavailable (retry after `Retry-After` seconds)",
        "database_unavailable",
        "the database is unavailable; retry after a few seconds",
        None,
    ),
}
# What an operation's own 404, 409 and 422 are about: only it can say (its resource, its state,
# its fields), so it must give their examples.
_SPECIFIC_STATUSES = (404, 409, 422)

ErrorExample = tuple[str, str, str | None]
"""``(code, message, field)`` of an error example."""


def error_responses(
    *statuses: int, examples: Mapping[int, ErrorExample] | None = None
) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` entries for these error statuses, with the envelope and an
    example each. ``examples`` gives the operation's own ``(code, message, field)`` for a
    status, required for 404, 409 and 422 (which resource, which state, which field)."""
    examples = examples or {}
    responses: dict[int | str, dict[str, Any]] = {}
    for status in statuses:
        description, code, message, field = _ERROR_DOCS[status]
        if status in examples:
            code, message, field = examples[status]
        elif status in _SPECIFIC_STATUSES:
            raise TypeError(f"error_responses({status}) needs the operation's own example")
        responses[status] = {
            "model": ErrorResponse,
            "description": description,
            "content": {"application/json": {"example": error_body(code, message, field)}},
        }
        if status == 429:
            responses[status]["headers"] = {
                "Retry-After": {
                    "description": "Seconds until the request can succeed",
                    "schema": {"type": "integer", "minimum": 1},
                }
            }
    return responses


def example_of(model: type[Any]) -> Any:
    """The first example in a schema model's ``json_schema_extra`` (every operation documents
    one: give the model ``model_config = ConfigDict(json_schema_extra={"examples": [...]})``)."""
    try:
        return model.model_config["json_schema_extra"]["examples"][0]  # type: ignore[index]
    except (KeyError, IndexError, TypeError) as error:
        raise TypeError(
            f"{model.__module__}.{model.__qualname__} has no json_schema_extra example; every "
            "operation of the API documents one"
        ) from error


def success_response(
    model: type[Any],
    status: int = 200,
    description: str = "Success",
    *,
    example: Any = None,
    headers: Mapping[str, Any] | None = None,
) -> dict:
    """OpenAPI ``responses`` entry for the success status, with ``example`` (the model's own
    when None) and the response ``headers`` documented."""
    entry: dict[str, Any] = {
        "description": description,
        "content": {
            "application/json": {"example": example_of(model) if example is None else example}
        },
    }
    if headers:
        entry["headers"] = dict(headers)
    return {status: entry}


def queued_example(model: type[Any]) -> dict[str, Any]:
    """``model``'s (a job's) example as it is when just queued."""
    return {
        **example_of(model),
        "status": "queued",
        "progress": 0.0,
        "stage": "queued",
        "attempts": 0,
        "result": None,
        "started_at": None,
        "finished_at": None,
    }


def cancel_responses(
    model: type[Any], *, label: str, not_found: ErrorExample, invalid_id: ErrorExample
) -> dict:
    """The responses of a job's ``POST .../cancel`` (one service for every kind of job:
    ``app.services.jobs.cancel_unfinished``): 202 with the job and its ``Location``, 404, 409
    ``job_finished``, 422. ``label`` names the kind of job as its messages do."""
    queued = queued_example(model)
    job_id = f"{queued['id'][:8]}-..."
    cancelled = {
        **queued,
        "status": "cancelled",
        "stage": "cancelled",
        "cancel_requested": True,
        "error": {"code": "cancelled", "message": "cancelled before it started", "field": None},
    }
    return {
        **success_response(
            model,
            202,
            "A queued job is cancelled at once; a running one has `cancel_requested` set and "
            "stops shortly. `Location` is the job's URL to poll",
            example=cancelled,
            headers=LOCATION_HEADER,
        ),
        **error_responses(
            404,
            409,
            422,
            examples={
                404: not_found,
                409: (
                    "job_finished",
                    f"{label} '{job_id}' already succeeded; only queued or running jobs can be "
                    "cancelled",
                    "job_id",
                ),
                422: invalid_id,
            },
        ),
    }


LOCATION_HEADER = {
    "Location": {
        "description": "Where to read the resource (and poll a job): its URL path.",
        "schema": {"type": "string", "format": "uri-reference"},
    }
}


def set_location(request: Request, response: Response, route: str, **path_params: Any) -> None:
    """``Location`` of a 201/202 answer: the path of ``route`` (an operation id), below the
    app's root path (a prefix a proxy mounts it under), relative so no host is guessed."""
    response.headers["Location"] = request.url_for(route, **path_params).path
