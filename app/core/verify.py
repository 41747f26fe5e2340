"""Descriptor matching and homography verification for place recognition (Havlena et al. Sec. 3.2).

Havlena et al. match the original descriptors with approximate nearest-neighbour search and fit a
homography by RANSAC with a 4-pixel threshold. Our approximate search is the vocabulary's own
first level: a descriptor is only compared with the descriptors of the same first-level cell
(about sqrt(K) cells), which makes a 4,096 x 4,096 match about a hundred times cheaper than the
exhaustive product. Matches are kept when they are mutual nearest neighbours within the cell and
pass Lowe's ratio test against the second neighbour in that cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numba
import numpy as np


def match_in_cells(
    query: np.ndarray,
    query_cells: np.ndarray,
    train: np.ndarray,
    train_cells: np.ndarray,
    *,
    ratio: float = 0.8,
    mutual: bool = True,
) -> np.ndarray:
    """(M, 2) int64 pairs (query index, train index) of matching unit descriptors.

    ``query`` (Nq, 128) and ``train`` (Nt, 128) float32 unit vectors, ``*_cells`` their (N,)
    first-level vocabulary cells. A pair is kept when the train descriptor is the query's nearest
    neighbour within its cell, its distance is below ``ratio`` times the second neighbour's (when
    the cell has a second one), and, with ``mutual``, the query is the train's nearest neighbour.
    Ties go to the lower sorted position, as ``np.argmax`` does. Compiled (numba): a per-cell
    loop in Python cost more than its products (about 100 cells of 30 x 40 descriptors per pair).
    """
    if len(query) == 0 or len(train) == 0:
        return np.zeros((0, 2), np.int64)
    q_order = np.argsort(query_cells, kind="stable")
    t_order = np.argsort(train_cells, kind="stable")
    q_sorted = query_cells[q_order]
    t_sorted = train_cells[t_order]
    common = np.intersect1d(q_sorted, t_sorted)
    bounds = np.stack(
        [
            np.searchsorted(q_sorted, common, "left"),
            np.searchsorted(q_sorted, common, "right"),
            np.searchsorted(t_sorted, common, "left"),
            np.searchsorted(t_sorted, common, "right"),
        ],
        axis=1,
    ).astype(np.int64)
    out = np.empty((len(query), 2), np.int64)
    count = _match_sorted_cells(
        np.ascontiguousarray(query, dtype=np.float32),
        q_order.astype(np.int64),
        np.ascontiguousarray(train, dtype=np.float32),
        t_order.astype(np.int64),
        bounds,
        float(ratio * ratio),
        bool(mutual),
        out,
    )
    return out[:count].copy()


@numba.njit(cache=True, fastmath=True)
def _match_sorted_cells(query, q_order, train, t_order, bounds, ratio_sq, mutual, out):  # noqa: ANN001, ANN202
    """Writes the pairs of :func:`match_in_cells` into ``out`` and returns their count.
    ``bounds`` (C, 4): per common cell, the query and train ranges in the sorted orders."""
    count = 0
    dim = query.shape[1]
    for c in range(bounds.shape[0]):
        a0, a1, b0, b1 = bounds[c, 0], bounds[c, 1], bounds[c, 2], bounds[c, 3]
        nq, nt = a1 - a0, b1 - b0
        best_sim = np.full(nq, -np.inf, np.float32)
        second_sim = np.full(nq, -np.inf, np.float32)
        best_of_query = np.zeros(nq, np.int64)
        train_best_sim = np.full(nt, -np.inf, np.float32)
        best_of_train = np.zeros(nt, np.int64)
        for i in range(nq):
            qi = q_order[a0 + i]
            for j in range(nt):
                tj = t_order[b0 + j]
                sim = np.float32(0.0)
                for d in range(dim):
                    sim += query[qi, d] * train[tj, d]
                if sim > best_sim[i]:
                    second_sim[i] = best_sim[i]
                    best_sim[i] = sim
                    best_of_query[i] = j
                elif sim > second_sim[i]:
                    second_sim[i] = sim
                if sim > train_best_sim[j]:
                    train_best_sim[j] = sim
                    best_of_train[j] = i
        for i in range(nq):
            j = best_of_query[i]
            # Unit vectors: squared distance = 2 - 2 cos.
            if nt > 1 and not (2.0 - 2.0 * best_sim[i]) < ratio_sq * (2.0 - 2.0 * second_sim[i]):
                continue
            if mutual and best_of_train[j] != i:
                continue
            out[count, 0] = q_order[a0 + i]
            out[count, 1] = t_order[b0 + j]
            count += 1
    return count


@dataclass(frozen=True)
class Verification:
    """Outcome of verifying one candidate: tentative matches, homography inliers, their ratio."""

    matches: int
    inliers: int
    inlier_ratio: float
    inlier_pairs: np.ndarray  # (I, 2) int64 (query index, candidate index)


def verify_homography(
    query_xy: np.ndarray,
    train_xy: np.ndarray,
    pairs: np.ndarray,
    *,
    ransac_px: float = 4.0,
    max_iters: int = 2000,
    confidence: float = 0.999,
    seed: int = 0,
    min_matches: int = 4,
) -> Verification:
    """Homography RANSAC (Havlena et al. Sec. 3.2) on matched (N, 2) positions.

    Positions are in the working resolution (the images resized to the index's max side), where
    ``ransac_px`` is meant. ``inlier_ratio`` = inliers / tentative matches. With fewer than
    ``min_matches`` tentative matches (e.g. the inliers required to qualify) RANSAC is skipped.
    """
    if len(pairs) < max(4, min_matches):
        return Verification(len(pairs), 0, 0.0, np.zeros((0, 2), np.int64))
    src = np.ascontiguousarray(query_xy[pairs[:, 0]], dtype=np.float32)
    dst = np.ascontiguousarray(train_xy[pairs[:, 1]], dtype=np.float32)
    cv2.setRNGSeed(seed)
    homography, mask = cv2.findHomography(
        src, dst, cv2.RANSAC, ransac_px, maxIters=max_iters, confidence=confidence
    )
    if homography is None or mask is None:
        return Verification(len(pairs), 0, 0.0, np.zeros((0, 2), np.int64))
    inlier = mask.ravel().astype(bool)
    count = int(inlier.sum())
    return Verification(len(pairs), count, count / len(pairs), pairs[inlier])


def verify_epipolar(
    query_xy: np.ndarray,
    train_xy: np.ndarray,
    pairs: np.ndarray,
    *,
    ransac_px: float = 1.5,
    max_iters: int = 10000,
    confidence: float = 0.9999,
    seed: int = 0,
    min_matches: int = 8,
) -> Verification:
    """Fundamental-matrix verification (epipolar constraint ``x'^T F x = 0``) by MAGSAC++.

    The homography of Havlena et al. holds only for a planar scene or a pure rotation: a statue
    or a facade with depth seen from two standpoints has no homography, so its true matches fail
    it. The fundamental matrix holds for any rigid scene seen by two pinhole cameras (Hartley &
    Zisserman Eq. (9.1)); OpenCV's USAC with MAGSAC++ scoring (Barath et al. 2020) is robust to
    the threshold, with degeneracy checks (DEGENSAC) against a dominant plane. ``ransac_px`` is
    the point-to-epipolar-line distance in working-resolution pixels. Returns the
    :class:`Verification` of :func:`verify_homography`; RANSAC is skipped below ``min_matches``.
    """
    if len(pairs) < max(8, min_matches):
        return Verification(len(pairs), 0, 0.0, np.zeros((0, 2), np.int64))
    src = np.ascontiguousarray(query_xy[pairs[:, 0]], dtype=np.float64)
    dst = np.ascontiguousarray(train_xy[pairs[:, 1]], dtype=np.float64)
    params = cv2.UsacParams()
    params.confidence = confidence
    params.maxIterations = max_iters
    params.threshold = ransac_px
    params.loMethod = cv2.LOCAL_OPTIM_SIGMA
    params.score = cv2.SCORE_METHOD_MAGSAC
    params.sampler = cv2.SAMPLING_UNIFORM
    params.randomGeneratorState = seed
    try:
        matrix, mask = cv2.findFundamentalMat(src, dst, params=params)
    except cv2.error:
        return Verification(len(pairs), 0, 0.0, np.zeros((0, 2), np.int64))
    if matrix is None or mask is None:
        return Verification(len(pairs), 0, 0.0, np.zeros((0, 2), np.int64))
    inlier = mask.ravel().astype(bool)
    count = int(inlier.sum())
    return Verification(len(pairs), count, count / len(pairs), pairs[inlier])
