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


class RunnerUpOut(BaseModel):
    place: str = Field(description="The best other place.")
    inliers: int = Field(ge=0, description="Its best candidate's two-view inliers.")


class MatchOut(BaseModel):
    image: str = Field(
        description="The best verified database image (its photo: `GET /databases/{name}/"
        "versions/{version}/images/{image}`)."
    )
    score: float = Field(description="Its tf-idf retrieval score.")
    inliers: int = Field(
        ge=0,
        description="Two-view inliers: fundamental matrix (MAGSAC++, 1.5 px at the working "
        "resolution) by default, homography (4 px) with the paper's rule.",
    )
    inlier_ratio: float = Field(ge=0.0, le=1.0, description="Inliers / tentative matches.")
    runner_up: RunnerUpOut | None = Field(
        default=None,
        description="The best other place among the verified candidates and its inliers (the "
        "default rule needs 1.5x these); null when no other place had any.",
    )
    inlier_keypoints: InlierKeypointsOut | None = Field(
        default=None,
        description="Only when asked for (`inlier_keypoints=true`): at most 300 of the "
        "two-view inliers, evenly spaced.",
    )


class PoseOut(BaseModel):
    qvec: list[float] = Field(description="cam_from_world rotation, quaternion w, x, y, z.")
    tvec: list[float] = Field(description="cam_from_world translation.")
    center: list[float] = Field(description="Camera centre in world coordinates.")
    inliers: int = Field(ge=0, description="2D-3D inliers of the absolute pose (>= 12).")
    focal_px: float | None = Field(
        default=None, description="Focal length in pixels: EXIF when known, refined or estimated."
    )


class LocalizeTiming(BaseModel):
    """Milliseconds per stage of one localization."""

    model_config = ConfigDict(extra="allow")

    features: float | None = Field(default=None, ge=0.0, description="SIFT extraction.")
    retrieval: float = Field(ge=0.0, description="Visual words and tf-idf scores.")
    verification: float = Field(ge=0.0, description="Two-view verification of the candidates.")
    pose: float = Field(ge=0.0, description="The 6-DoF pose: 2D-3D matching and absolute pose.")
    total: float = Field(ge=0.0, description="The whole query.")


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
                        "runner_up": {"place": "sacre_coeur", "inliers": 21},
                    },
                    "pose": {
                        "qvec": [0.99, 0.01, -0.12, 0.0],
                        "tvec": [0.4, -0.1, 2.3],
                        "center": [-0.9, 0.1, -2.2],
                        "inliers": 388,
                        "focal_px": 2431.7,
                    },
                    "reason": None,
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

    image: str = Field(description="The query photo's file name.")
    location: str | None = Field(description="The recognised place, null when none verified.")
    match: MatchOut | None = Field(
        description="The verified database image of `location`; null when none."
    )
    pose: PoseOut | None = Field(description="6-DoF pose when registered (enough inliers).")
    reason: str | None = Field(
        default=None,
        description="Why there is no place or no pose, in numbers a user can act on (e.g. "
        "`best candidate sacre_coeur/0003.jpg: 9 inliers, needs 15`, `pose: 7 2D-3D matches in "
        "lund_door, needs 12`, `this database has no 3D points`); null when both were found.",
    )
    timing_ms: LocalizeTiming = Field(description="Milliseconds per stage, and `total`.")
    database: str = Field(description="The database used.")
    version: int = Field(ge=1, description="Its version used (the latest when none was given).")
