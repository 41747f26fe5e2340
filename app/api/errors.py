"""The one error convention of the API: every error body is
``{"error": {"code", "message", "field"}}``.

Handlers for the service layer's :class:`InputError` (and its typed subclasses), for request
validation errors and for HTTP errors raised by the framework (unknown route, body too large)
are installed by :func:`install_error_handlers`; :func:`error_responses` documents them in the
OpenAPI spec of each operation.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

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
    400: "bad_request",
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


async def _http_error(_request: Request, error: Exception) -> JSONResponse:
    assert isinstance(error, StarletteHTTPException)
    code = CODE_BY_STATUS.get(error.status_code, "http_error")
    message = str(error.detail) if error.detail else code.replace("_", " ")
    return JSONResponse(
        error_body(code, message),
        status_code=error.status_code,
        headers=getattr(error, "headers", None),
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
        "database 'lund' belongs to another key; only its owner or an admin may publish into it",
        "database",
    ),
    404: ("Not found", "not_found", "no dataset with id '0b6a3f52-...'", None),
    409: (
        "Conflict with the resource's state",
        "dataset_not_ready",
        "dataset '0b6a3f52-...' is running; reductions need an indexed dataset",
        "dataset_id",
    ),
    413: (
        "Request body or archive content too large",
        "payload_too_large",
        "Content Too Large",
        None,
    ),
    429: (
        "A per-key limit (QUOTA_JOBS, LOCALIZE_RATE); `Retry-After` says when to try again",
        "localize_rate_exceeded",
        "this key is over LOCALIZE_RATE = 2 queries per second; retry after 1 s",
        None,
    ),
    422: (
        "Invalid input (names the field)",
        "invalid_input",
        "params.cover_number: Input should be greater than or equal to 1",
        "params.cover_number",
    ),
    500: (
        "Unexpected server error (logged)",
        "internal_error",
        "internal server error; the log has the details",
        None,
    ),
}


def error_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` entries for these error statuses, with the envelope and an
    example each."""
    responses: dict[int | str, dict[str, Any]] = {}
    for status in statuses:
        description, code, message, field = _ERROR_DOCS[status]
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


def success_response(model: type[Any], status: int = 200, description: str = "Success") -> dict:
    """OpenAPI ``responses`` entry for the success status, with the model's example."""
    return {
        status: {
            "description": description,
            "content": {"application/json": {"example": example_of(model)}},
        }
    }
