"""Shapes shared by every resource: the error envelope, job status, pagination."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]
"""Lifecycle of a job (and of a dataset, whose status is its index job's)."""

JOB_STATUSES: tuple[str, ...] = ("queued", "running", "succeeded", "failed", "cancelled")

SQL_INTEGER_MAX = 2**31 - 1
"""The largest value of an SQL ``INTEGER`` column (version numbers) and the bound of every
integer the API reads into SQL (offsets, versions): anything larger cannot match a row, and an
unbounded one overflows the driver (int64 at most)."""


class ErrorDetail(BaseModel):
    code: str = Field(description="Stable machine-readable error code, e.g. `invalid_input`.")
    message: str = Field(description="What was wrong and what is accepted, for a person.")
    field: str | None = Field(
        default=None,
        description="The request field at fault (`params.cover_number`, `archive`), when one is.",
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
    limit: int = Field(ge=1, le=500)
    offset: int = Field(ge=0, le=SQL_INTEGER_MAX)
