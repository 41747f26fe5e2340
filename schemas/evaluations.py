"""Evaluation jobs: what a reduction costs in localization, measured on uploaded query photos."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from schemas.common import ErrorDetail, JobStatus, PageInfo


class VersionRef(BaseModel):
    database: str
    version: int = Field(ge=1)


class Quartiles(BaseModel):
    q1: float
    median: float
    q3: float


class DatabaseSize(BaseModel):
    images: int = Field(ge=0)
    points: int = Field(ge=0)
    bytes: int = Field(ge=0, description="Bytes on disk of the version's directory.")


class VersionEvaluation(BaseModel):
    """Havlena et al. Tables 1, 2 and 4 for one version: place recognition counts (they add up to
    ``queries``), registered poses, pose errors after a similarity alignment, query times."""

    database: str
    version: int
    size: DatabaseSize
    queries: int
    correctly_localized: int = Field(description="Verified match in the query's own place.")
    wrongly_localized: int = Field(description="Verified match in another place.")
    not_localized: int = Field(description="No candidate passed verification.")
    localized_unlabelled: int = Field(
        default=0, description="Localized queries without an expected place."
    )
    registered: int = Field(description="Queries with a pose of at least `min_inliers` inliers.")
    min_registered_inliers: int
    with_ground_truth: int | None = Field(
        description="Registered queries compared with the ground truth (null without one)."
    )
    position_error: Quartiles | None = Field(
        description="Camera centre errors in the ground truth's units, after aligning the "
        "version's model onto the ground truth by a similarity (Umeyama)."
    )
    rotation_error_deg: Quartiles | None
    alignment: dict[str, Any] | None = Field(
        description="`images` used for the alignment, its `scale` and residual `rms`."
    )
    timing_ms: dict[str, Any] = Field(
        description="Per stage (`features`, `retrieval`, `verification`, `pose`, `total`): "
        "`p50`, `p90`, `p99`, `mean` in milliseconds."
    )
    per_query: list[dict[str, Any]] = Field(
        description="One entry per query: image, expected_location, location, outcome, match, "
        "pose, registered, pose_inliers, position_error, rotation_error_deg, timing_ms."
    )


class EvaluationResult(BaseModel):
    evaluations: list[VersionEvaluation] = Field(description="One per version, in request order.")


_EXAMPLE = {
    "id": "7d1f0a3b-2c4e-4f5a-8b9c-0d1e2f3a4b5c",
    "status": "succeeded",
    "progress": 1.0,
    "stage": "done",
    "attempts": 1,
    "cancel_requested": False,
    "versions": [{"database": "landmarks", "version": 1}, {"database": "landmarks", "version": 2}],
    "queries": 6,
    "places": ["lund_door", "sacre_coeur"],
    "ground_truth": True,
    "result": {
        "evaluations": [
            {
                "database": "landmarks",
                "version": 2,
                "size": {"images": 6, "points": 5210, "bytes": 9400000},
                "queries": 6,
                "correctly_localized": 6,
                "wrongly_localized": 0,
                "not_localized": 0,
                "localized_unlabelled": 0,
                "registered": 3,
                "min_registered_inliers": 12,
                "with_ground_truth": 3,
                "position_error": {"q1": 0.4, "median": 0.6, "q3": 0.9},
                "rotation_error_deg": {"q1": 0.1, "median": 0.2, "q3": 0.3},
                "alignment": {"images": 9, "scale": 1.14, "rms": 0.001},
                "timing_ms": {"total": {"p50": 620.0, "p90": 910.0, "p99": 990.0, "mean": 650.0}},
                "per_query": [],
            }
        ]
    },
    "error": None,
    "created_at": "2026-12-13T10:00:00Z",
    "started_at": "2026-12-13T10:00:01Z",
    "finished_at": "2026-12-13T10:00:09Z",
}


class EvaluationOut(BaseModel):
    """An evaluation job. The job row in SQL is the truth: this is a snapshot of it."""

    model_config = ConfigDict(use_enum_values=True, json_schema_extra={"examples": [_EXAMPLE]})

    id: str
    status: JobStatus
    progress: float = Field(ge=0.0, le=1.0)
    stage: str | None
    attempts: int = Field(ge=0)
    cancel_requested: bool
    versions: list[VersionRef] = Field(description="The versions evaluated, in request order.")
    queries: int = Field(ge=0, description="Query photos in the uploaded archive.")
    places: list[str] = Field(description="Expected places: the archive's folders.")
    ground_truth: bool = Field(description="Whether the archive held a ground-truth model.")
    result: EvaluationResult | None = Field(description="Set when `status` is `succeeded`.")
    error: ErrorDetail | None
    created_at: datetime
    started_at: datetime | None = None
    finished_at: datetime | None = None


class EvaluationPage(PageInfo):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [{"items": [_EXAMPLE], "total": 1, "limit": 50, "offset": 0}]
        }
    )

    items: list[EvaluationOut]
