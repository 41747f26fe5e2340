"""POST /localize: the answer of `slimloc localize` for one photo, plus the database used."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class InlierKeypointsOut(BaseModel):
    query: list[list[float]] = Field(description="(I, 2) x, y in the query photo's pixels.")
    database: list[list[float]] = Field(
        description="(I, 2) x, y of the same inliers in the database photo's pixels."
    )
    query_size: list[int] = Field(description="Width, height of the query photo.")
    database_size: list[int] = Field(description="Width, height of the database photo.")


class MatchOut(BaseModel):
    image: str = Field(
        description="The best verified database image (its photo: `GET /databases/{name}/"
        "versions/{version}/images/{image}`)."
    )
    score: float = Field(description="Its tf-idf retrieval score.")
    inliers: int = Field(ge=0, description="Homography inliers (RANSAC, 4 px by default).")
    inlier_ratio: float = Field(ge=0.0, le=1.0)
    inlier_keypoints: InlierKeypointsOut | None = Field(
        default=None,
        description="Only when asked for (`inlier_keypoints=true`): at most 300 of the "
        "homography inliers, evenly spaced.",
    )


class PoseOut(BaseModel):
    qvec: list[float] = Field(description="cam_from_world rotation, quaternion w, x, y, z.")
    tvec: list[float] = Field(description="cam_from_world translation.")
    center: list[float] = Field(description="Camera centre in world coordinates.")
    inliers: int = Field(ge=0, description="2D-3D inliers of the absolute pose.")


class LocalizeOut(BaseModel):
    model_config = ConfigDict(
        extra="allow",
        json_schema_extra={
            "examples": [
                {
                    "image": "query.jpg",
                    "location": "lund_door",
                    "match": {
                        "image": "lund_door/DSC_0003.JPG",
                        "score": 0.31,
                        "inliers": 412,
                        "inlier_ratio": 0.58,
                    },
                    "pose": {
                        "qvec": [0.99, 0.01, -0.12, 0.0],
                        "tvec": [0.4, -0.1, 2.3],
                        "center": [-0.9, 0.1, -2.2],
                        "inliers": 388,
                    },
                    "timing_ms": {
                        "features": 180.2,
                        "retrieval": 3.1,
                        "verification": 41.7,
                        "pose": 60.3,
                        "total": 285.3,
                    },
                    "database": "landmarks",
                    "version": 2,
                }
            ]
        },
    )

    image: str
    location: str | None = Field(description="The recognised place, null when none verified.")
    match: MatchOut | None
    pose: PoseOut | None = Field(description="6-DoF pose when registered (enough inliers).")
    timing_ms: dict[str, float] = Field(description="Milliseconds per stage, and `total`.")
    database: str
    version: int = Field(ge=1)
