"""Measures of how well a (reduced) database still localizes photos.

The measures are those of Havlena et al. Sec. 3.2-3.4 and Park et al. Sec. 4:

- place recognition (Havlena Sec. 3.2, Table 1): a query is *correctly localized* when the
  verified database image belongs to the query's place, *wrongly localized* when it belongs to
  another place, *not localized* when no candidate passed verification;
- registration (Havlena Sec. 3.4, Table 4; Park Sec. 4): a query is *registered* when its pose has
  at least 12 inliers (Li et al.'s methodology, which both papers follow);
- accuracy (Havlena Sec. 3.4): median and quartile camera position errors against ground-truth
  poses, after a similarity alignment of the database model's frame onto the ground truth's
  (Umeyama, 1991), and rotation errors in degrees;
- query time percentiles.

Everything here is a pure function of the localizer's answers; :func:`evaluate_queries` runs the
localizer over a query set and assembles them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from app.core.errors import InputError

#: A pose counts as registered with at least this many inliers (Havlena Sec. 3.4, after Li et al.).
MIN_REGISTERED_INLIERS = 12
#: Fewer common images than this cannot fix a similarity (7 DoF) robustly.
MIN_ALIGNMENT_IMAGES = 3

OUTCOMES = ("correct", "wrong", "none", "unlabelled")


class _PosedImage(Protocol):
    name: str
    qvec: np.ndarray
    tvec: np.ndarray


class _PosedModel(Protocol):
    images: dict[int, Any]


# --------------------------------------------------------------------------------------------
# Geometry


def similarity_transform(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares similarity ``dst ~ s * R @ src + t`` (Umeyama, PAMI 1991, Eq. (40)-(42)).

    ``src`` and ``dst`` are ``(N, 3)`` corresponding points, ``N >= 3`` not all collinear.
    Returns ``(s, R, t)``: scale ``s > 0``, rotation ``R`` ``(3, 3)`` with ``det(R) = +1`` (the
    reflection case is excluded by the sign correction of Eq. (43)), translation ``t`` ``(3,)``.
    """
    src = np.asarray(src, dtype=np.float64)
    dst = np.asarray(dst, dtype=np.float64)
    if src.ndim != 2 or src.shape[1] != 3 or src.shape != dst.shape:
        raise ValueError(f"expected two (N, 3) arrays of equal shape, got {src.shape}, {dst.shape}")
    if src.shape[0] < 3:
        raise ValueError(f"a similarity needs at least 3 point pairs, got {src.shape[0]}")
    mean_src = src.mean(axis=0)
    mean_dst = dst.mean(axis=0)
    src_c = src - mean_src
    dst_c = dst - mean_dst
    var_src = float((src_c**2).sum()) / src.shape[0]
    if var_src <= 1e-300:
        raise ValueError("the source points coincide: no similarity is defined")
    covariance = dst_c.T @ src_c / src.shape[0]
    U, singular, Vt = np.linalg.svd(covariance)
    sign = np.ones(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        sign[2] = -1.0
    R = U @ np.diag(sign) @ Vt
    s = float((singular * sign).sum() / var_src)
    t = mean_dst - s * R @ mean_src
    return s, R, t


def qvec_to_rotation(qvec: np.ndarray) -> np.ndarray:
    """Rotation matrix ``(3, 3)`` of a unit quaternion ``(w, x, y, z)`` (COLMAP's convention)."""
    w, x, y, z = np.asarray(qvec, dtype=np.float64) / np.linalg.norm(qvec)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def camera_center(qvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    """World position ``(3,)`` of a camera with pose cam_from_world ``(qvec, tvec)``: ``-R^T t``."""
    return -qvec_to_rotation(qvec).T @ np.asarray(tvec, dtype=np.float64)


def rotation_angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle in degrees of the relative rotation ``R_a R_b^T`` (geodesic distance on SO(3))."""
    cos_angle = (np.trace(R_a @ R_b.T) - 1.0) / 2.0
    return math.degrees(math.acos(min(1.0, max(-1.0, cos_angle))))


@dataclass(frozen=True)
class FrameAlignment:
    """Similarity mapping the database model's frame onto the ground truth's.

    ``X_gt = scale * rotation @ X_db + translation``; estimated from the camera centres of
    ``images`` database images present in both models; ``rms`` is the residual of those centres
    after alignment, in ground-truth units.
    """

    scale: float
    rotation: np.ndarray
    translation: np.ndarray
    images: int
    rms: float

    def center(self, center_db: np.ndarray) -> np.ndarray:
        return self.scale * self.rotation @ center_db + self.translation

    def cam_from_world_rotation(self, R_db: np.ndarray) -> np.ndarray:
        # x_cam = R_db X_db + t = R_db R^T (X_gt - t) / s + t: the camera rotation in the ground
        # truth's frame is R_db R^T (the scale only changes the translation).
        return R_db @ self.rotation.T

    def to_dict(self) -> dict:
        return {"images": self.images, "scale": self.scale, "rms": self.rms}


def name_index(names: Sequence[str]) -> dict[str, str]:
    """Map full names, and base names unique among ``names``, to the full name."""
    index = {name: name for name in names}
    basenames: dict[str, list[str]] = {}
    for name in names:
        basenames.setdefault(Path(name).name, []).append(name)
    for base, full in basenames.items():
        if len(full) == 1:
            index.setdefault(base, full[0])
    return index


def match_image_name(name: str, index: dict[str, str]) -> str | None:
    """The name in ``index`` (see :func:`name_index`) that ``name`` refers to, if any.

    Names match exactly, or by base name when one of them has no folder part (a database of
    several places names its images ``place/file``, a model of one place just ``file``); two
    names in different folders never match (``castle/0000.jpg`` is not ``fountain/0000.jpg``).
    """
    if name in index:
        return index[name]
    base = Path(name).name
    candidate = index.get(base)
    if candidate is None:
        return None
    if base == name or Path(candidate).name == candidate:
        return candidate
    return None


def _poses_by_name(model: _PosedModel) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    return {
        image.name: (np.asarray(image.qvec, np.float64), np.asarray(image.tvec, np.float64))
        for image in model.images.values()
    }


def common_images(reference_names: Sequence[str], truth_names: Sequence[str]) -> dict[str, str]:
    """One-to-one ``reference name -> truth name`` pairs (:func:`match_image_name`); a truth
    image claimed by several reference images (``a/0000.jpg`` and ``b/0000.jpg`` against a bare
    ``0000.jpg``) is ambiguous and left out."""
    truth_index = name_index(list(truth_names))
    pairs = {}
    claims: dict[str, int] = {}
    for name in reference_names:
        match = match_image_name(name, truth_index)
        if match is not None:
            pairs[name] = match
            claims[match] = claims.get(match, 0) + 1
    return {ref: truth for ref, truth in pairs.items() if claims[truth] == 1}


def align_frames(
    reference: _PosedModel, ground_truth: _PosedModel, *, field: str = "ground_truth"
) -> FrameAlignment:
    """Similarity from ``reference``'s frame to ``ground_truth``'s from their common cameras.

    Images are matched one-to-one by name (:func:`common_images`). Raises :class:`InputError`
    (naming ``field``) when fewer than three images are shared or their centres are degenerate.
    """
    reference_poses = _poses_by_name(reference)
    truth_poses = _poses_by_name(ground_truth)
    src, dst = [], []
    for name, match in sorted(common_images(list(reference_poses), list(truth_poses)).items()):
        src.append(camera_center(*reference_poses[name]))
        dst.append(camera_center(*truth_poses[match]))
    if len(src) < MIN_ALIGNMENT_IMAGES:
        sample = ", ".join(sorted(truth_poses)[:3]) or "none"
        if len(src) == len(reference_poses):
            problem = (
                f"the database model has only {len(src)} registered image(s), all in the ground "
                f"truth; aligning its frame to the ground truth's needs {MIN_ALIGNMENT_IMAGES}"
                " (a reduced database is aligned through its source database while that exists)"
            )
        else:
            problem = (
                f"{len(src)} of the database model's {len(reference_poses)} images appear in "
                f"the ground truth (its images: {sample}, ...); at least "
                f"{MIN_ALIGNMENT_IMAGES} must share names to align the frames"
            )
        raise InputError(problem, field=field)
    src_arr, dst_arr = np.array(src), np.array(dst)
    try:
        s, R, t = similarity_transform(src_arr, dst_arr)
    except ValueError as error:
        raise InputError(f"cannot align the frames: {error}", field=field) from error
    residual = dst_arr - (s * src_arr @ R.T + t)
    rms = float(np.sqrt((residual**2).sum(axis=1).mean()))
    return FrameAlignment(scale=s, rotation=R, translation=t, images=len(src), rms=rms)


def reference_model(database: Any) -> Any:
    """The model whose frame a database's poses are in, for aligning it to a ground truth.

    A reduced database (``write_subset``) keeps its source's frame but may keep too few cameras
    of a place to fix a similarity on its own (a chain keyframes -> points keeps even fewer), so
    the manifests' provenance (``parent``, else ``source``) is followed up the chain of
    databases that still exist, and the model with the most registered images among them is
    used; ``None`` when none has a model."""
    from app.core.database import LocalizationDatabase, is_database_dir

    best = getattr(database, "model", None)
    manifest = getattr(database, "manifest", None) or {}
    seen: set[Path] = set()
    while True:
        provenance = manifest.get("provenance") or {}
        candidate = provenance.get("parent") or provenance.get("source")
        if not candidate or not is_database_dir(Path(candidate)):
            return best
        path = Path(candidate).resolve()
        if path in seen:  # a database rewritten over its own ancestor
            return best
        seen.add(path)
        ancestor = LocalizationDatabase.open(path)
        model = ancestor.model
        if model is not None and (best is None or model.num_images > best.num_images):
            best = model
        manifest = ancestor.manifest or {}


# --------------------------------------------------------------------------------------------
# Statistics


def quartiles(values: Sequence[float]) -> dict[str, float] | None:
    """``{"q1", "median", "q3"}`` of ``values`` (linear interpolation), ``None`` when empty."""
    array = np.asarray(values, dtype=np.float64)
    if array.size == 0:
        return None
    q1, median, q3 = np.percentile(array, [25, 50, 75])
    return {"q1": float(q1), "median": float(median), "q3": float(q3)}


def percentiles(values: Sequence[float], levels: Sequence[int] = (50, 90, 99)) -> dict | None:
    """``{"p50": ..., "p90": ..., "mean": ...}`` of ``values``, ``None`` when empty."""
    array = np.asarray(values, dtype=np.float64)
    if array.size == 0:
        return None
    out = {f"p{level}": float(np.percentile(array, level)) for level in levels}
    out["mean"] = float(array.mean())
    return out


def place_outcome(result: dict, expected_location: str | None) -> str:
    """Havlena Sec. 3.2: ``"correct"``, ``"wrong"`` or ``"none"``; ``"unlabelled"`` when the
    query has no expected place but was localized somewhere."""
    location = result.get("location")
    if location is None:
        return "none"
    if expected_location is None:
        return "unlabelled"
    return "correct" if location == expected_location else "wrong"


def is_registered(result: dict, *, min_inliers: int = MIN_REGISTERED_INLIERS) -> bool:
    """A pose with at least ``min_inliers`` inliers (Havlena Sec. 3.4, Table 4)."""
    pose = result.get("pose")
    return pose is not None and int(pose.get("inliers", 0)) >= min_inliers


def count_outcomes(outcomes: Sequence[str]) -> dict[str, int]:
    """Counts per outcome, named as ``slimloc evaluate`` prints them."""
    return {
        "correctly_localized": sum(o == "correct" for o in outcomes),
        "wrongly_localized": sum(o == "wrong" for o in outcomes),
        "not_localized": sum(o == "none" for o in outcomes),
        "localized_unlabelled": sum(o == "unlabelled" for o in outcomes),
    }


# --------------------------------------------------------------------------------------------
# Running a query set


def _plain(value: Any) -> Any:
    """``value`` with numpy scalars and arrays turned into JSON-ready Python values."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(item) for item in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


class _Localizer(Protocol):
    def localize(self, image: Path | bytes, *, name: str | None = None) -> dict: ...


@dataclass(frozen=True)
class QueryFeatures:
    """Features of one query extracted once (``features`` is an
    :class:`app.core.features.ImageFeatures`), to localize against several databases built with
    the same index configuration; ``extraction_ms`` is added to each answer's timing."""

    features: Any
    extraction_ms: float


def extract_query_features(localizer: Any, queries: Sequence[Path]) -> list[QueryFeatures]:
    """Extract each query's features as ``localizer.localize`` would (same index config)."""
    from app.core.features import image_features

    config = localizer.index_config
    out = []
    for query in queries:
        started = time.perf_counter()
        features = image_features(
            Path(query),
            name=Path(query).name,
            max_size=config.max_size,
            max_features=config.max_features,
            max_pixels=config.max_pixels,
        )
        out.append(QueryFeatures(features, (time.perf_counter() - started) * 1000.0))
    return out


def evaluate_queries(
    localizer: _Localizer,
    queries: Sequence[Path],
    *,
    expected_locations: Sequence[str | None],
    ground_truth: _PosedModel | None = None,
    reference: _PosedModel | None = None,
    min_registered_inliers: int = MIN_REGISTERED_INLIERS,
    query_features: Sequence[QueryFeatures] | None = None,
    should_stop: Callable[[], bool] | None = None,
    progress: Callable[[float, str], None] | None = None,
) -> dict:
    """Localize every query and measure the answers (Havlena Tables 1, 2, 4; Park Tables 1-2).

    ``queries`` are photo paths, ``expected_locations[i]`` the place query ``i`` was taken at
    (``None``: unknown, counted as ``localized_unlabelled`` when localized). With a
    ``ground_truth`` model (poses of the database images and of the queries, matched by image
    name), the database model's frame -- ``reference``, by default ``localizer.database.model`` --
    (or its source's, see :func:`reference_model`) is aligned onto it by a similarity fixed by
    the database images present in both, and the
    registered queries' position and rotation errors are measured in the ground truth's frame.

    Returns a dict with ``queries``, the counts of :func:`count_outcomes`, ``registered``,
    ``position_error`` / ``rotation_error_deg`` (``{"q1","median","q3"}`` or ``None``),
    ``alignment``, ``timing_ms`` (percentiles of per-query totals and per stage) and
    ``per_query`` (one entry per query). ``query_features`` (from
    :func:`extract_query_features`) skips feature extraction, for evaluating many databases on
    one query set. Raises :class:`InputError` when the ground truth's image names do not match
    the database's or the queries'.
    """
    queries = [Path(q) for q in queries]
    if len(expected_locations) != len(queries):
        raise ValueError(f"{len(queries)} queries but {len(expected_locations)} expected locations")
    if not queries:
        raise InputError("no query photos to evaluate", field="queries")
    if query_features is not None and len(query_features) != len(queries):
        raise ValueError(f"{len(queries)} queries but {len(query_features)} query features")

    alignment: FrameAlignment | None = None
    truth_poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    truth_index: dict[str, str] = {}
    if ground_truth is not None:
        if reference is None:
            database = getattr(localizer, "database", None)
            reference = reference_model(database) if database is not None else None
        if reference is None:
            raise InputError(
                "the database has no 3D model, so poses cannot be compared with a ground truth",
                field="ground_truth",
            )
        alignment = align_frames(reference, ground_truth)
        truth_poses = _poses_by_name(ground_truth)
        truth_index = name_index(list(truth_poses))
        covered = [q.name for q in queries if match_image_name(q.name, truth_index) is not None]
        if not covered:
            raise InputError(
                f"none of the {len(queries)} query photos (e.g. {queries[0].name}) appears in "
                "the ground truth by name",
                field="ground_truth",
            )

    per_query: list[dict] = []
    for position, (query, expected) in enumerate(zip(queries, expected_locations, strict=True)):
        if should_stop is not None and should_stop():
            raise InterruptedError("evaluation cancelled")
        started = time.perf_counter()
        if query_features is None:
            result = localizer.localize(query, name=query.name)
            extraction_ms = 0.0
        else:
            result = localizer.localize_features(query_features[position].features, name=query.name)
            extraction_ms = query_features[position].extraction_ms
        wall_ms = (time.perf_counter() - started) * 1000.0 + extraction_ms
        timing = {k: float(v) for k, v in (result.get("timing_ms") or {}).items()}
        if query_features is not None:
            timing["features"] = extraction_ms
            timing["total"] = timing.get("total", wall_ms - extraction_ms) + extraction_ms
        timing.setdefault("total", wall_ms)
        outcome = place_outcome(result, expected)
        registered = is_registered(result, min_inliers=min_registered_inliers)
        pose = result.get("pose")
        entry: dict[str, Any] = {
            "image": query.name,
            "expected_location": expected,
            "location": result.get("location"),
            "outcome": outcome,
            "match": _plain(result.get("match")),
            "pose": _plain(pose),
            "registered": registered,
            "pose_inliers": int(pose["inliers"]) if pose is not None else 0,
            "position_error": None,
            "rotation_error_deg": None,
            "timing_ms": timing,
        }
        if alignment is not None and registered:
            entry["position_error"], entry["rotation_error_deg"] = _pose_error(
                entry, alignment, truth_poses, truth_index
            )
        per_query.append(entry)
        if progress is not None:
            progress((position + 1) / len(queries), "localize")

    return summarize(per_query, alignment=alignment, min_registered_inliers=min_registered_inliers)


def _pose_error(
    entry: dict,
    alignment: FrameAlignment,
    truth_poses: dict[str, tuple[np.ndarray, np.ndarray]],
    truth_index: dict[str, str],
) -> tuple[float | None, float | None]:
    """(position error, rotation error in degrees) of one registered query, or Nones when the
    ground truth has no pose for it."""
    match = match_image_name(entry["image"], truth_index)
    pose = entry.get("pose")
    if match is None or pose is None:
        return None, None
    q_true, t_true = truth_poses[match]
    qvec, tvec = np.asarray(pose["qvec"], np.float64), np.asarray(pose["tvec"], np.float64)
    center_est = alignment.center(camera_center(qvec, tvec))
    position = float(np.linalg.norm(center_est - camera_center(q_true, t_true)))
    rotation = rotation_angle_deg(
        alignment.cam_from_world_rotation(qvec_to_rotation(qvec)), qvec_to_rotation(q_true)
    )
    return position, rotation


def compare_with_ground_truth(
    per_query: Sequence[dict], ground_truth: _PosedModel, *, reference: _PosedModel
) -> dict:
    """Pose errors of already localized queries (``per_query`` of :func:`evaluate_queries`)
    against another ground truth, without localizing again: ``{"alignment", "with_ground_truth",
    "position_error", "rotation_error_deg"}``."""
    alignment = align_frames(reference, ground_truth)
    truth_poses = _poses_by_name(ground_truth)
    truth_index = name_index(list(truth_poses))
    errors = [
        _pose_error(entry, alignment, truth_poses, truth_index)
        for entry in per_query
        if entry.get("registered")
    ]
    errors = [e for e in errors if e[0] is not None]
    return {
        "alignment": alignment.to_dict(),
        "with_ground_truth": len(errors),
        "position_error": quartiles([e[0] for e in errors]),
        "rotation_error_deg": quartiles([e[1] for e in errors]),
    }


def summarize(
    per_query: Sequence[dict],
    *,
    alignment: FrameAlignment | None = None,
    min_registered_inliers: int = MIN_REGISTERED_INLIERS,
) -> dict:
    """The aggregate measures of :func:`evaluate_queries` from its ``per_query`` entries."""
    outcomes = [entry["outcome"] for entry in per_query]
    position_errors = [e["position_error"] for e in per_query if e["position_error"] is not None]
    rotation_errors = [
        e["rotation_error_deg"] for e in per_query if e["rotation_error_deg"] is not None
    ]
    stages = sorted({stage for e in per_query for stage in e["timing_ms"]})
    timing = {
        stage: percentiles([e["timing_ms"][stage] for e in per_query if stage in e["timing_ms"]])
        for stage in stages
    }
    return {
        "queries": len(per_query),
        **count_outcomes(outcomes),
        "registered": sum(bool(e["registered"]) for e in per_query),
        "min_registered_inliers": min_registered_inliers,
        "with_ground_truth": len(position_errors) if alignment is not None else None,
        "position_error": quartiles(position_errors),
        "rotation_error_deg": quartiles(rotation_errors),
        "alignment": alignment.to_dict() if alignment is not None else None,
        "timing_ms": timing,
        "per_query": list(per_query),
    }
