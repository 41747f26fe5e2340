"""Versioned localization databases: immutable outputs of reductions."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel, ConfigDict, Field

from schemas.reductions import ReductionKind, ReductionMethod, ReductionParams, ReductionStatistics

_VERSION_EXAMPLE = {
    "name": "landmarks",
    "version": 2,
    "dataset_id": "0b6a3f52-6f1e-4c2a-9d7e-3c1d2f4a5b60",
    "job_id": "5f0c2d1e-8a7b-4c3d-9e2f-1a0b9c8d7e6f",
    "kind": "keyframes",
    "method": "ilp",
    "params": {"cover_number": 1, "threshold": 0.05},
    "statistics": {
        "before": {"images": 14, "points": 5120, "bytes": 9175040},
        "after": {"images": 4, "points": 2210, "bytes": 2621440},
        "lower_bound": 4.0,
        "optimal": True,
    },
    "created_at": "2026-12-13T10:00:03Z",
    "checksum": "sha256:9f2c0d4e5a1b...",
    "size_bytes": 1843200,
}


class VersionOut(BaseModel):
    """The manifest of one published version; published versions never change."""

    model_config = ConfigDict(
        use_enum_values=True, json_schema_extra={"examples": [_VERSION_EXAMPLE]}
    )

    name: str = Field(description="The database.")
    version: int = Field(ge=1, description="The version number (1, 2, ...).")
    dataset_id: str | None = Field(description="The dataset the version was reduced from.")
    job_id: str | None = Field(description="The reduction job that wrote it.")
    kind: ReductionKind = Field(description="What the reduction selected.")
    method: ReductionMethod = Field(description="How it selected.")
    params: ReductionParams = Field(description="The core parameters the reduction ran with.")
    statistics: ReductionStatistics = Field(
        description="Sizes before and after, the solver's bound and optimality."
    )
    created_at: datetime
    checksum: str = Field(description="Checksum of the version's content (every file, by path).")
    size_bytes: int = Field(ge=0, description="Bytes on disk of the version's directory.")


class VersionList(BaseModel):
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"name": "landmarks", "items": [_VERSION_EXAMPLE]}]}
    )

    name: str = Field(description="The database.")
    items: list[VersionOut] = Field(
        description="Every version, newest first: the first is the latest."
    )


class DatabaseOut(BaseModel):
    name: str = Field(description="The database (lower-case letters, digits, `.`, `_`, `-`).")
    versions: int = Field(ge=0, description="Number of published versions.")
    latest_version: int | None = Field(description="The newest version; null without one.")
    created_at: datetime = Field(description="When its first version was published.")
    updated_at: datetime | None = Field(description="When the latest version was published.")


class DatabaseList(BaseModel):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "items": [
                        {
                            "name": "landmarks",
                            "versions": 2,
                            "latest_version": 2,
                            "created_at": "2026-12-13T10:00:02Z",
                            "updated_at": "2026-12-13T10:00:03Z",
                        }
                    ]
                }
            ]
        }
    )

    items: list[DatabaseOut] = Field(description="Every database, by name.")


class TopViewCamera(BaseModel):
    image: str = Field(description="The database image.")
    position: list[float] = Field(description="Its camera centre on the ground plane (u, v).")


class TopViewOut(BaseModel):
    """One place of a version seen from above, as data to draw (with a localized camera)."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "database": "landmarks",
                    "version": 2,
                    "place": "lund_door",
                    "units": "SfM model units",
                    "basis": [[0.99, 0.0, -0.12], [0.01, -1.0, 0.02]],
                    "points_total": 2210,
                    "points": [[15.2, 0.4], [16.0, -2.1]],
                    "cameras": [{"image": "lund_door/DSC_0001.JPG", "position": [0.1, 5.2]}],
                    "bounds": [[-0.5, -6.6], [19.4, 5.3]],
                }
            ]
        }
    )

    database: str
    version: int = Field(ge=1)
    place: str = Field(description="The place drawn.")
    units: str = Field(description="Units of every position (an SfM model has no metric scale).")
    basis: list[list[float]] = Field(
        description="(2, 3): a world point X (e.g. a pose's `center`) is at `basis @ X`."
    )
    points_total: int = Field(ge=0, description="The place's 3D points in this version.")
    points: list[list[float]] = Field(
        description="(P, 2) ground-plane positions of at most 4000 of them (a random sample)."
    )
    cameras: list[TopViewCamera] = Field(description="The place's database cameras.")
    bounds: list[list[float]] = Field(
        description="[[u_min, v_min], [u_max, v_max]]: the points' 1-99 % box with the cameras."
    )
