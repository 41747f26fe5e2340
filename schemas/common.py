"""Shapes shared by every resource: the enums, the error envelope, pagination.

Each enum is one ``StrEnum``: the spec has one component for it (``#/components/schemas/
JobStatus``...), used by every schema and query parameter, so a generated client has one type
per enum. The models that hold them set ``use_enum_values``: the values they store are plain
strings, as before.
"""

from __future__ import annotations

from enum import StrEnum

from pydantic import BaseModel, ConfigDict, Field

API_VERSION = "1.1.0"
"""``info.version`` of the spec: semantic versioning of the HTTP contract (docs/api.md,
"Versioning"): a breaking change bumps the major version."""


class JobStatus(StrEnum):
    """Lifecycle of a job (and of a dataset, whose status is its index job's)."""

    queued = "queued"
    running = "running"
    succeeded = "succeeded"
    failed = "failed"
    cancelled = "cancelled"


JOB_STATUSES: tuple[str, ...] = tuple(status.value for status in JobStatus)


class ErrorCode(StrEnum):
    """Every ``error.code`` the API answers (in an error body or a job's ``error``).

    Adding one is a breaking change for generated clients (their enums are closed):
    ``tests/api/test_openapi.py`` checks that every code the sources raise is listed here."""

    # Request validation (422) and the framework's own errors.
    invalid_input = "invalid_input"
    invalid_json = "invalid_json"
    invalid_body = "invalid_body"
    method_not_allowed = "method_not_allowed"
    unsupported_media_type = "unsupported_media_type"
    http_error = "http_error"
    # Keys, ownership and limits.
    unauthorized = "unauthorized"
    forbidden = "forbidden"
    payload_too_large = "payload_too_large"
    quota_bytes_exceeded = "quota_bytes_exceeded"
    quota_jobs_exceeded = "quota_jobs_exceeded"
    localize_rate_exceeded = "localize_rate_exceeded"
    # Resources and their state.
    not_found = "not_found"
    conflict = "conflict"
    dataset_not_ready = "dataset_not_ready"
    job_finished = "job_finished"
    in_use = "in_use"
    # Uploaded archives, photos and models.
    archive_too_large = "archive_too_large"
    unsafe_archive = "unsafe_archive"
    bad_layout = "bad_layout"
    unexpected_files = "unexpected_files"
    no_images = "no_images"
    unreadable_image = "unreadable_image"
    image_too_large = "image_too_large"
    model_mismatch = "model_mismatch"
    ground_truth_mismatch = "ground_truth_mismatch"
    not_a_database = "not_a_database"
    vocabulary_mismatch = "vocabulary_mismatch"
    # Jobs that did not succeed.
    index_failed = "index_failed"
    cancelled = "cancelled"
    worker_lost = "worker_lost"
    job_failed = "job_failed"
    job_crashed = "job_crashed"
    unknown_job_kind = "unknown_job_kind"
    out_of_memory = "out_of_memory"
    storage_error = "storage_error"
    # The server.
    internal_error = "internal_error"
    unavailable = "unavailable"
    database_unavailable = "database_unavailable"


SQL_INTEGER_MAX = 2**31 - 1
"""The largest value of an SQL ``INTEGER`` column (version numbers) and the bound of every
integer the API reads into SQL (offsets, versions): anything larger cannot match a row, and an
unbounded one overflows the driver (int64 at most)."""


class ErrorDetail(BaseModel):
    model_config = ConfigDict(use_enum_values=True)

    code: ErrorCode = Field(description="Stable machine-readable error code, e.g. `invalid_input`.")
    message: str = Field(description="What was wrong and what is accepted, for a person.")
    field: str | None = Field(
        default=None,
        description="The request field at fault (`params.cover_number`, `archive`, a path "
        "parameter such as `job_id`), when one is.",
    )


class ErrorResponse(BaseModel):
    """Every 4xx (and 5xx) answer of the API has this body."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "error": {
                        "code": "invalid_input",
                        "message": "Input should be greater than or equal to 1",
                        "field": "params.cover_number",
                    }
                }
            ]
        }
    )

    error: ErrorDetail


class PageInfo(BaseModel):
    """Offset pagination: ``items`` holds at most ``limit`` rows starting at ``offset`` of
    ``total`` matching rows, newest first."""

    total: int = Field(ge=0, description="Number of rows matching the filter.")
    limit: int = Field(ge=1, le=500, description="The page size asked for.")
    offset: int = Field(ge=0, le=SQL_INTEGER_MAX, description="Rows skipped before `items`.")
