"""Reduction jobs: keyframe selection (Havlena et al.), point reduction (Park et al.), or both."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationInfo, field_validator

from schemas.common import ErrorDetail, JobStatus, PageInfo


def _whole_float_to_int(value: Any) -> Any:
    # JSON Schema's "integer" is any number with a zero fractional part (2.0 included); the
    # strict model would refuse such a float, so the spec and the behaviour would disagree.
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


WholeNumber = Annotated[int, BeforeValidator(_whole_float_to_int)]
"""An integer; a JSON number with a zero fractional part (``30.0``) counts as one."""

# Upper bounds of the core parameters: each is far beyond any useful value, and keeps the
# job's arithmetic inside the machine integers and finite floats the cores compute with, so a
# 202 means the job can run.
MAX_COVER_NUMBER = 10_000
MAX_MIN_POINTS = 1_000_000
MAX_GRID = 8  # app.core.pointcover.MAX_GRID (tests/api/test_reductions_validation.py checks)
MAX_THRESHOLD = 1_000_000.0
MAX_PRICE = 1_000_000.0
MAX_TIME_LIMIT_S = 86_400.0


class ReductionKind(StrEnum):
    """What a reduction selects: images, 3D points, or keyframes and then their points."""

    keyframes = "keyframes"
    points = "points"
    both = "both"


class ReductionMethod(StrEnum):
    """How: greedy, an ILP solved by HiGHS, or the exact connected dominating set."""

    greedy = "greedy"
    ilp = "ilp"
    exact = "exact"


class GraphKind(StrEnum):
    """The image graph of keyframe selection."""

    tfidf = "tfidf"
    covisibility = "covisibility"


class PointWeights(StrEnum):
    """The cost of a point in point reduction."""

    uniform = "uniform"
    visibility = "visibility"


# A database name becomes a folder name in the artifact store and a URL path segment.
DATABASE_NAME_PATTERN = r"^[a-z0-9][a-z0-9_.-]{0,63}$"
DatabaseName = Annotated[
    str,
    Field(
        pattern=DATABASE_NAME_PATTERN,
        description="Lower-case letters, digits, `.`, `_` and `-`; 1-64 characters, starting "
        "with a letter or digit.",
        examples=["lund-door"],
    ),
]


class ReductionParams(BaseModel):
    """Parameters of the cores; every field is optional and validated here, unknown fields are
    rejected."""

    # Strict numbers and booleans; the enums take their JSON strings (strict enums would want
    # Python members) and store them as plain strings.
    model_config = ConfigDict(
        extra="forbid", strict=True, allow_inf_nan=False, use_enum_values=True
    )

    cover_number: WholeNumber = Field(
        default=1,
        ge=1,
        le=MAX_COVER_NUMBER,
        description="Keyframes: every image must be similar to at least this many keyframes "
        "(itself included), the k of a k-fold dominating set (Havlena et al. Sec. 3.1).",
    )
    graph: GraphKind = Field(
        default="tfidf",
        strict=False,
        description="Keyframes: the image graph. `tfidf`: tf-idf similarity of the images' "
        "visual words (Havlena et al. Sec. 2.3); `covisibility`: the number of 3D points two "
        "images share in the dataset's SfM model (needs a model; geometrically verified, and "
        "on our benchmark keeps more places recognized at the same size).",
    )
    threshold: float | None = Field(
        default=None,
        ge=0.0,
        le=MAX_THRESHOLD,
        description="Keyframes: edge weight at or above which two images are neighbours: a "
        "tf-idf cosine similarity in [0, 1] for `graph` `tfidf`, a number of shared points for "
        "`covisibility`; null (the default) takes the 70 % quantile of the within-place edge "
        "weights, which kept >= 95 % of the full database's recognitions on our benchmark "
        "(images left with no neighbour are kept; docs/keyframes.md, 'Default threshold').",
    )
    connect: bool = Field(
        default=True,
        description="Keyframes: add connectors so the keyframes form a connected dominating set.",
    )
    min_points: WholeNumber = Field(
        default=20,
        ge=1,
        le=MAX_MIN_POINTS,
        description="Points: every training image must still see at least this many kept "
        "points (b of Park et al. Eq. (3)).",
    )
    # The bounds sit inside the union (beside a validator they would not reach the spec).
    grid: (
        Annotated[Annotated[int, Field(ge=1, le=MAX_GRID)], BeforeValidator(_whole_float_to_int)]
        | None
    ) = Field(
        default=None,
        description="Points: spread. Each image is also cut into grid x grid cells, and every "
        "cell must keep ceil(min_points / grid^2) of the points it sees (all of them when it "
        "sees fewer), so the kept points cover the whole frame and poses stay accurate. 1 is "
        "Park et al.'s problem. null (the default) takes 3, or 1 when `cooccurrence` is set "
        "(Eq. (4) counts pairs per image and cannot be combined with cells: grid > 1 with a "
        "co-occurrence weight is refused). docs/pointcover.md, 'Spread'.",
        examples=[3],
    )
    weights: PointWeights = Field(
        default="uniform",
        strict=False,
        description="Points: cost of a point, 1 (`uniform`) or inversely related to the number "
        "of images that see it (`visibility`, Park et al. Sec. 3.1).",
    )
    slack: float | None = Field(
        default=None,
        ge=0.0,
        le=MAX_PRICE,
        description="Points: lambda of Park et al. Eq. (5), the price of each missing "
        "observation; null makes the coverage constraints hard.",
    )
    cooccurrence: float = Field(
        default=0.0,
        ge=0.0,
        le=MAX_PRICE,
        description="Points: weight W of the co-occurrence term Q of Park et al. Eq. (4).",
    )
    time_limit: float = Field(
        default=60.0,
        gt=0.0,
        le=MAX_TIME_LIMIT_S,
        description="Seconds the solver may run (ILP/exact), at most a day; it then returns its "
        "best solution and the proven bound.",
    )
    mip_gap: float = Field(
        default=1e-4, ge=0.0, lt=1.0, description="Relative MIP gap at which the solver stops."
    )

    @field_validator("threshold")
    @classmethod
    def _similarity_in_range(cls, threshold: float | None, info: ValidationInfo) -> float | None:
        if info.data.get("graph") == "tfidf" and threshold is not None and threshold > 1.0:
            raise ValueError(
                "a tf-idf similarity is in [0, 1]; thresholds above 1 (numbers of shared "
                "points) need graph 'covisibility'"
            )
        return threshold

    @field_validator("cooccurrence")
    @classmethod
    def _cooccurrence_per_image(cls, cooccurrence: float, info: ValidationInfo) -> float:
        grid = info.data.get("grid")
        if cooccurrence and grid is not None and grid > 1:
            raise ValueError(
                "the co-occurrence term (Eq. (4)) counts point pairs per image and cannot be "
                "combined with spread cells: use grid 1 (or leave grid out) with cooccurrence"
            )
        return cooccurrence


class ReductionCreate(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        use_enum_values=True,
        json_schema_extra={
            "examples": [
                {
                    "dataset_id": "0b6a3f52-6f1e-4c2a-9d7e-3c1d2f4a5b60",
                    "database": "landmarks",
                    "kind": "keyframes",
                    "method": "ilp",
                    "params": {"cover_number": 1, "threshold": 0.05, "time_limit": 30},
                }
            ]
        },
    )

    dataset_id: str = Field(
        min_length=1, max_length=64, description="An indexed dataset (`status` `succeeded`)."
    )
    database: DatabaseName
    kind: ReductionKind = Field(
        description="`keyframes` (images), `points` (3D points of the dataset's model) or "
        "`both` (keyframes, then the submodel they see, then its points)."
    )
    method: ReductionMethod = Field(
        default="greedy",
        description="`greedy`, `ilp` (HiGHS), or `exact` (exact connected dominating set; "
        "keyframes and both only, the points stage of `both` then uses the ILP).",
    )
    params: ReductionParams = Field(
        default_factory=ReductionParams,
        description="The core parameters, each optional: the defaults are filled in.",
    )

    @field_validator("method")
    @classmethod
    def _exact_needs_keyframes(cls, method: str, info: ValidationInfo) -> str:
        if method == "exact" and info.data.get("kind") == "points":
            raise ValueError(
                "method 'exact' applies to keyframe selection: use it with kind 'keyframes' "
                "or 'both'; kind 'points' accepts 'greedy' or 'ilp'"
            )
        return method


class DatabaseStats(BaseModel):
    """The size of a localization database (``LocalizationDatabase.stats()``)."""

    model_config = ConfigDict(extra="allow")

    images: int = Field(ge=0, description="Database images.")
    points: int = Field(ge=0, description="3D points of its model (0 without one).")
    observations: int | None = Field(default=None, ge=0, description="2D-3D observations.")
    features: int | None = Field(default=None, ge=0, description="Stored keypoints.")
    places: list[str] = Field(default_factory=list, description="Its places.")
    vocabulary_size: int | None = Field(default=None, ge=0, description="Visual words.")
    bytes: int = Field(ge=0, description="Bytes on disk of the database's directory.")


class KeyframeStatistics(BaseModel):
    """The keyframe stage (``slimloc reduce-images``' JSON, Havlena et al. Sec. 3): the selected
    images and the solver's certificate. More fields (components, connectors, timings) may
    follow."""

    model_config = ConfigDict(extra="allow")

    selected: list[str] = Field(description="The keyframes: dominating set and connectors.")
    size: int = Field(ge=0, description="Number of keyframes.")
    lower_bound: float | None = Field(
        description="Proven lower bound on the minimum (connected) dominating set."
    )
    gap: float | None = Field(description="`(size - lower_bound) / size`.")
    optimal: bool = Field(description="Whether `size` is proven minimal.")
    status: str = Field(description="The solver's status, e.g. `optimal`, `time_limit`.")
    method: str = Field(description="The method that ran.")
    kept_images: int | None = Field(
        default=None, ge=0, description="Images kept: the keyframes and the uncoverable ones."
    )
    threshold: float | None = Field(default=None, description="The edge threshold used.")
    runtime_s: float | None = Field(default=None, ge=0.0)


class PointStatistics(BaseModel):
    """The point stage (``slimloc reduce-points``' JSON, Park et al. Eqs. (3)-(5)): the kept
    model point ids and the solver's certificate. More fields may follow."""

    model_config = ConfigDict(extra="allow")

    selected_points: list[int] = Field(description="Model point ids kept.")
    size: int = Field(ge=0, description="Number of points kept.")
    points_total: int = Field(ge=0, description="Points of the model reduced.")
    min_points: int = Field(ge=0, description="b: points each image must still see.")
    grid: int = Field(
        default=1,
        ge=1,
        description="The spread grid used: each of an image's grid x grid cells kept "
        "ceil(min_points / grid^2) of its points (1: none, Park et al.'s problem).",
    )
    objective: float | None = Field(description="Value of the objective solved.")
    lower_bound: float | None = Field(description="Proven lower bound on its optimum.")
    gap: float | None = Field(description="Relative gap between objective and bound.")
    optimal: bool = Field(description="Whether the objective is proven optimal.")
    status: str = Field(description="The solver's status.")
    method: str = Field(description="The method that ran.")
    runtime_s: float | None = Field(default=None, ge=0.0)


class ReductionStatistics(BaseModel):
    """What a reduction did (``app.core.reduce.reduce_database``): sizes before and after, the
    proven lower bound and optimality of the last stage, and each stage's own numbers. Every
    reduction writes them all; each may be absent from a version published otherwise."""

    model_config = ConfigDict(extra="allow", use_enum_values=True)

    kind: ReductionKind | None = Field(default=None, description="The kind that ran.")
    method: ReductionMethod | None = Field(default=None, description="The method that ran.")
    params: dict[str, Any] | None = Field(
        default=None, description="The core parameters, as the job ran them."
    )
    before: DatabaseStats | None = Field(default=None, description="The dataset's full database.")
    after: DatabaseStats | None = Field(default=None, description="The published version.")
    after_keyframes: DatabaseStats | None = Field(
        default=None, description="`both` only: the keyframes' database, before its points."
    )
    lower_bound: float | None = Field(
        default=None,
        description="The last stage's proven lower bound (keyframes, or points for `points` "
        "and `both`).",
    )
    optimal: bool | None = Field(
        default=None, description="Whether the last stage is proven optimal."
    )
    runtime_s: float | None = Field(default=None, ge=0.0, description="Seconds the core ran.")
    keyframes: KeyframeStatistics | None = Field(
        default=None, description="The keyframe stage (`keyframes`, `both`)."
    )
    points: PointStatistics | None = Field(
        default=None, description="The point stage (`points`, `both`)."
    )


class ReductionResult(BaseModel):
    database: str = Field(description="The database the version was published into.")
    version: int = Field(ge=1, description="The version published.")
    checksum: str | None = Field(default=None, description="Content checksum of the version.")
    size_bytes: int | None = Field(default=None, ge=0, description="Bytes on disk.")
    statistics: ReductionStatistics


class ReductionOut(BaseModel):
    """A reduction job. The job row in SQL is the truth: this is a snapshot of it."""

    model_config = ConfigDict(
        use_enum_values=True,
        json_schema_extra={
            "examples": [
                {
                    "id": "5f0c2d1e-8a7b-4c3d-9e2f-1a0b9c8d7e6f",
                    "status": "succeeded",
                    "progress": 1.0,
                    "stage": "done",
                    "attempts": 1,
                    "cancel_requested": False,
                    "dataset_id": "0b6a3f52-6f1e-4c2a-9d7e-3c1d2f4a5b60",
                    "database": "landmarks",
                    "kind": "keyframes",
                    "method": "ilp",
                    "params": {"cover_number": 1, "threshold": 0.05},
                    "result": {
                        "database": "landmarks",
                        "version": 2,
                        "statistics": {
                            "kind": "keyframes",
                            "method": "ilp",
                            "before": {"images": 14, "points": 5120, "bytes": 9175040},
                            "after": {"images": 4, "points": 2210, "bytes": 2621440},
                            "lower_bound": 4.0,
                            "optimal": True,
                            "runtime_s": 0.41,
                        },
                    },
                    "error": None,
                    "created_at": "2026-12-13T10:00:00Z",
                    "started_at": "2026-12-13T10:00:01Z",
                    "finished_at": "2026-12-13T10:00:03Z",
                }
            ]
        },
    )

    id: str
    status: JobStatus
    progress: float = Field(ge=0.0, le=1.0)
    stage: str | None = Field(description="What the job is doing now (the core's stage name).")
    attempts: int = Field(ge=0, description="How many times a worker started this job.")
    cancel_requested: bool
    dataset_id: str | None
    database: str
    kind: ReductionKind
    method: ReductionMethod
    params: ReductionParams = Field(description="The validated parameters, defaults filled in.")
    result: ReductionResult | None = Field(description="Set when `status` is `succeeded`.")
    error: ErrorDetail | None = Field(
        description="Why the job failed (or was cancelled), in the shape of an API error."
    )
    created_at: datetime
    started_at: datetime | None = None
    finished_at: datetime | None = None


class ReductionPage(PageInfo):
    items: list[ReductionOut]
