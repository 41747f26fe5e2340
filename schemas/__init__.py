"""Pydantic request and response models: the API contract, nothing else."""

from schemas.common import (
    API_VERSION,
    JOB_STATUSES,
    SQL_INTEGER_MAX,
    ErrorCode,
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
    DatabaseStats,
    GraphKind,
    PointWeights,
    ReductionCreate,
    ReductionKind,
    ReductionMethod,
    ReductionOut,
    ReductionPage,
    ReductionParams,
    ReductionResult,
    ReductionStatistics,
)

__all__ = [
    "API_VERSION",
    "DATABASE_NAME_PATTERN",
    "JOB_STATUSES",
    "SQL_INTEGER_MAX",
    "CheckOut",
    "DatabaseList",
    "DatabaseOut",
    "DatabaseStats",
    "DatasetOut",
    "DatasetPage",
    "ErrorCode",
    "ErrorDetail",
    "ErrorResponse",
    "GraphKind",
    "HealthOut",
    "JobStatus",
    "LocalizeOut",
    "MatchOut",
    "ModelFormat",
    "PageInfo",
    "PlaceOut",
    "PointWeights",
    "PoseOut",
    "ReadyOut",
    "ReductionCreate",
    "ReductionKind",
    "ReductionMethod",
    "ReductionOut",
    "ReductionPage",
    "ReductionParams",
    "ReductionResult",
    "ReductionStatistics",
    "TopViewOut",
    "VersionList",
    "VersionOut",
]
