"""2D-3D matching with per-point descriptor statistics and 6-DoF pose (Park et al. Sec. 3.2).

Every 3D point carries the mean and the diagonal variance of the descriptors of its observations
(Park et al. Sec. 3.2: covariance ``C_y`` of the point's descriptors, only its diagonal kept). A
query descriptor z matches point y when the two are mutual nearest neighbours (bidirectionally
consistent, Park et al. Sec. 3.2) and the Mahalanobis distance of Eq. (6),
``d = sqrt((z - mean)^T (C + I)^-1 (z - mean))`` with C diagonal, is at most a threshold. The
alternative is Lowe's ratio test on the same mutual nearest neighbours. Descriptor statistics are
taken in COLMAP's uint8 RootSIFT scale (0-255, :mod:`app.core.features`): the ``+ I`` of Eq. (6)
is a regularizer of one grey level squared there, as in the paper's SIFT units.

Nearest neighbours are searched within first-level vocabulary cells (:mod:`app.core.verify`).
The pose is pycolmap's LO-RANSAC P3P (known focal length) or its focal-estimating variant
(unknown focal length), each followed by non-linear refinement of the pose, the focal length and
one radial distortion coefficient (:func:`estimate_pose`); a query is registered with at least 12
inliers (Havlena et al. Sec. 3.4, after Li et al.).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.core.features import descriptors_unit
from app.core.verify import match_in_cells


@dataclass
class PointDescriptors:
    """Descriptor statistics of P points: ``mean`` and ``variance`` (P, 128) float32 in uint8
    RootSIFT units, ``num_observations`` (P,) int64."""

    mean: np.ndarray
    variance: np.ndarray
    num_observations: np.ndarray


def point_descriptor_statistics(
    obs_point: np.ndarray, descriptors: np.ndarray, num_points: int
) -> PointDescriptors:
    """Mean and diagonal variance of each point's observation descriptors (Park et al. Sec. 3.2).

    ``obs_point`` (O,) index of the point of each observation, ``descriptors`` (O, 128) uint8.
    The variance is the unbiased per-dimension sample variance (the diagonal of ``Y Y^T / (m-1)``;
    Park et al. write ``Y Y^T``, equal for the common m = 2, but growing with m); 0 for m = 1.
    """
    obs_point = np.asarray(obs_point, dtype=np.int64)
    d = np.asarray(descriptors, dtype=np.float64)
    counts = np.bincount(obs_point, minlength=num_points).astype(np.int64)
    sums = np.zeros((num_points, d.shape[1]))
    np.add.at(sums, obs_point, d)
    mean = sums / np.maximum(counts, 1)[:, None]
    squares = np.zeros_like(sums)
    np.add.at(squares, obs_point, (d - mean[obs_point]) ** 2)
    variance = squares / np.maximum(counts - 1, 1)[:, None]
    return PointDescriptors(mean.astype(np.float32), variance.astype(np.float32), counts)


def mahalanobis_distance(
    query: np.ndarray, mean: np.ndarray, variance: np.ndarray, *, prior: float = 1.0
) -> np.ndarray:
    """Eq. (6) of Park et al., row by row: (M,) distances of (M, 128) query descriptors to the
    (M, 128) means with diagonal covariance ``variance + prior * I`` (the paper's C + I)."""
    diff = np.asarray(query, dtype=np.float32) - mean
    return np.sqrt((diff * diff / (variance + prior)).sum(axis=1))


def match_2d_3d(
    query_descriptors: np.ndarray,
    query_cells: np.ndarray,
    points: PointDescriptors,
    point_unit: np.ndarray,
    point_cells: np.ndarray,
    *,
    method: str = "mahalanobis",
    mahalanobis_threshold: float = 40.0,
    variance_prior: float = 1.0,
    ratio: float = 0.8,
) -> np.ndarray:
    """(M, 2) int64 pairs (query feature, point) of 2D-3D matches (Park et al. Sec. 3.2).

    ``query_descriptors`` (N, 128) uint8; ``point_unit`` (P, 128) float32 unit mean descriptors;
    ``*_cells`` first-level vocabulary cells. ``method``: "mahalanobis" (mutual nearest
    neighbours, then Eq. (6) <= threshold) or "ratio" (mutual nearest neighbours passing Lowe's
    ratio test).
    """
    if method not in ("mahalanobis", "ratio"):
        raise ValueError(f"unknown 2D-3D matching method {method!r}")
    query_unit = descriptors_unit(query_descriptors)
    pairs = match_in_cells(
        query_unit,
        query_cells,
        point_unit,
        point_cells,
        ratio=ratio if method == "ratio" else 1.0,
        mutual=True,
    )
    if method == "ratio" or len(pairs) == 0:
        return pairs
    distance = mahalanobis_distance(
        query_descriptors[pairs[:, 0]],
        points.mean[pairs[:, 1]],
        points.variance[pairs[:, 1]],
        prior=variance_prior,
    )
    return pairs[distance <= mahalanobis_threshold]


@dataclass(frozen=True)
class PoseEstimate:
    """cam_from_world ``qvec`` (4,) w,x,y,z and ``tvec`` (3,); ``center`` (3,) world position;
    ``focal_px`` used (estimated when it was unknown); ``inliers`` count and (M,) bool mask."""

    qvec: np.ndarray
    tvec: np.ndarray
    center: np.ndarray
    focal_px: float
    inliers: int
    inlier_mask: np.ndarray

    def to_dict(self) -> dict:
        return {
            "qvec": [float(v) for v in self.qvec],
            "tvec": [float(v) for v in self.tvec],
            "center": [float(v) for v in self.center],
            "inliers": int(self.inliers),
            "focal_px": float(self.focal_px),
        }


def qvec_to_rotation(qvec: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of a unit quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(qvec, dtype=np.float64) / np.linalg.norm(qvec)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def estimate_pose(
    points2d: np.ndarray,
    points3d: np.ndarray,
    *,
    width: int,
    height: int,
    focal_px: float | None,
    ransac_px: float,
    min_inliers: int = 12,
    seed: int = 0,
    self_calibrate: bool = True,
) -> PoseEstimate | None:
    """Absolute pose from (M, 2) image points (COLMAP pixel convention) and (M, 3) world points.

    Known focal (EXIF): P3P LO-RANSAC with that focal length. Unknown focal: pycolmap's
    focal-estimating minimal solver (``estimate_focal_length``) from an initial guess of 1.2 x
    the long side (COLMAP's default prior). The principal point is the image centre. Refinement
    then also refines the focal length and one radial distortion coefficient (a SIMPLE_RADIAL
    camera) when ``self_calibrate``: EXIF focal lengths are often a few percent off (lund_door's
    2312 px against 2433 px from SfM), which with a fixed focal moved held-out camera centres
    by 20 % of the camera spread along the optical axis, against 0.2-0.9 % self-calibrated. A
    self-calibration that ends implausibly (focal outside 0.5-2x the initial value, |k| > 0.3)
    is replaced by the pose-only refinement. Returns None with fewer than ``min_inliers``.
    """
    if len(points2d) < max(4, min_inliers):
        return None
    known = focal_px is not None and focal_px > 0
    focal = float(focal_px) if known else 1.2 * max(width, height)
    p2 = np.ascontiguousarray(points2d, dtype=np.float64)
    p3 = np.ascontiguousarray(points3d, dtype=np.float64)
    result = camera = None
    if self_calibrate:
        result, camera = _absolute_pose(
            p2, p3, width, height, focal, known, ransac_px, seed, radial=True
        )
        if result is not None:
            f, k = float(camera.params[0]), float(camera.params[3])
            if not (0.5 * focal < f < 2.0 * focal and abs(k) < 0.3):
                result = None
    if result is None:
        result, camera = _absolute_pose(
            p2, p3, width, height, focal, known, ransac_px, seed, radial=False
        )
    if result is None or int(result["num_inliers"]) < min_inliers:
        return None
    rigid = result["cam_from_world"]
    x, y, z, w = np.asarray(rigid.rotation.quat, dtype=np.float64)
    qvec = np.array([w, x, y, z])
    if qvec[0] < 0:
        qvec = -qvec
    tvec = np.asarray(rigid.translation, dtype=np.float64)
    center = -qvec_to_rotation(qvec).T @ tvec
    return PoseEstimate(
        qvec,
        tvec,
        center,
        float(camera.params[0]),
        int(result["num_inliers"]),
        np.asarray(result["inlier_mask"], dtype=bool),
    )


def _absolute_pose(p2, p3, width, height, focal, known, ransac_px, seed, *, radial):
    import pycolmap

    params = [focal, width / 2.0, height / 2.0] + ([0.0] if radial else [])
    camera = pycolmap.Camera(
        model="SIMPLE_RADIAL" if radial else "SIMPLE_PINHOLE",
        width=int(width),
        height=int(height),
        params=params,
    )
    estimation = pycolmap.AbsolutePoseEstimationOptions()
    estimation.estimate_focal_length = not known
    estimation.ransac.max_error = float(ransac_px)
    estimation.ransac.random_seed = seed
    estimation.ransac.min_inlier_ratio = 0.01
    estimation.ransac.max_num_trials = 5000
    refinement = pycolmap.AbsolutePoseRefinementOptions()
    refinement.refine_focal_length = radial or not known
    refinement.refine_extra_params = radial
    result = pycolmap.estimate_and_refine_absolute_pose(p2, p3, camera, estimation, refinement)
    return result, camera
