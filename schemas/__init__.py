"""Pydantic request and response models: the API contract, nothing else."""

from schemas.common import (
    JOB_STATUSES,
    SQL_INTEGER_MAX,
    ErrorDetail,
    ErrorResponse,
    JobStatus,
    PageInfo,
)
from schemas.databases import DatabaseList, DatabaseOut, TopViewOut, VersionList, VersionOut
from schemas.datasets import DatasetOut, DatasetPage, ModelFormat, PlaceOut
from schemas.health import CheckOut, HealthOut, ReadyOut
from schemas.localize import LocalizeOut, MatchOut, PoseOut
from schemas.reductions import (
    DATABASE_NAME_PATTERN,
    ReductionCreate,
    ReductionKind,
    ReductionMethod,
    ReductionOut,
    ReductionPage,
    ReductionParams,
    ReductionResult,
)

__all__ = [
    "DATABASE_NAME_PATTERN",
    "JOB_STATUSES",
    "SQL_INTEGER_MAX",
    "CheckOut",
    "DatabaseList",
    "DatabaseOut",
    "DatasetOut",
    "DatasetPage",
    "ErrorDetail",
    "ErrorResponse",
    "HealthOut",
    "JobStatus",
    "LocalizeOut",
    "MatchOut",
    "ModelFormat",
    "PageInfo",
    "PlaceOut",
    "PoseOut",
    "ReadyOut",
    "ReductionCreate",
    "ReductionKind",
    "ReductionMethod",
    "ReductionOut",
    "ReductionPage",
    "ReductionParams",
    "ReductionResult",
    "TopViewOut",
    "VersionList",
    "VersionOut",
]
