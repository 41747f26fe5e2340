"""The query parameters of every list operation: a status filter and offset pagination.

One definition, so the lists of datasets, reductions and evaluations read them alike (the
same descriptions, bounds and enum component in the spec)."""

from __future__ import annotations

from typing import Annotated

from fastapi import Query

from app.api.errors import ErrorExample
from schemas import SQL_INTEGER_MAX, JobStatus

MAX_PAGE_SIZE = 500

StatusQuery = Annotated[
    list[JobStatus] | None,
    Query(description="Only rows with these statuses (repeat the parameter for several)."),
]
LimitQuery = Annotated[
    int, Query(ge=1, le=MAX_PAGE_SIZE, description="Page size: rows in `items`, at most 500.")
]
OffsetQuery = Annotated[
    int,
    Query(
        ge=0,
        le=SQL_INTEGER_MAX,
        description="Rows to skip (newest first); the next page starts at `offset + limit`.",
    ),
]

PAGE_LIMIT_EXAMPLE: ErrorExample = (
    "invalid_input",
    f"limit: Input should be less than or equal to {MAX_PAGE_SIZE}",
    "limit",
)
"""The 422 of a list operation."""


def statuses(status: list[JobStatus] | None) -> list[str] | None:
    """The filter's plain values (the services compare strings)."""
    return [JobStatus(value).value for value in status] if status else None
