"""Uploaded datasets: photos in one folder per place, optionally with an SfM model."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from schemas.common import ErrorDetail, JobStatus, PageInfo

ModelFormat = Literal["colmap", "bundler", "nvm"]


class PlaceOut(BaseModel):
    name: str = Field(description="The place's folder name in the archive.")
    images: int = Field(ge=0)


class DatasetOut(BaseModel):
    model_config = ConfigDict(
        use_enum_values=True,
        json_schema_extra={
            "examples": [
                {
                    "id": "0b6a3f52-6f1e-4c2a-9d7e-3c1d2f4a5b60",
                    "name": "landmarks",
                    "status": "succeeded",
                    "progress": 1.0,
                    "stage": "done",
                    "job_id": "c2e9a1b0-3d4f-4e5a-8b6c-7d8e9f0a1b2c",
                    "images": 14,
                    "places": [
                        {"name": "lund_door", "images": 8},
                        {"name": "sacre_coeur", "images": 6},
                    ],
                    "model_format": "colmap",
                    "points": 5120,
                    "errors": [],
                    "created_at": "2026-12-13T10:00:00Z",
                }
            ]
        },
    )

    id: str
    name: str
    status: JobStatus = Field(description="The status of the dataset's index job.")
    progress: float = Field(ge=0.0, le=1.0, description="Progress of the index job.")
    stage: str | None = Field(description="Stage of the index job.")
    job_id: str | None = Field(description="The index job (features, vocabulary, tf-idf, graph).")
    images: int = Field(ge=0, description="Number of photos over all places.")
    places: list[PlaceOut]
    model_format: ModelFormat | None = Field(
        description="Format of the SfM model that came with the photos, if any."
    )
    points: int | None = Field(
        description="3D points of the indexed model; null without a model or before indexing."
    )
    errors: list[ErrorDetail] = Field(description="Why indexing failed, when it did.")
    created_at: datetime


class DatasetPage(PageInfo):
    items: list[DatasetOut]
