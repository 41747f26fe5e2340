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
    """
    if len(query) == 0 or len(train) == 0:
        return np.zeros((0, 2), np.int64)
    q_order = np.argsort(query_cells, kind="stable")
    t_order = np.argsort(train_cells, kind="stable")
    q_sorted = query_cells[q_order]
    t_sorted = train_cells[t_order]
    common = np.intersect1d(q_sorted, t_sorted)
    q_lo = np.searchsorted(q_sorted, common, "left")
    q_hi = np.searchsorted(q_sorted, common, "right")
    t_lo = np.searchsorted(t_sorted, common, "left")
    t_hi = np.searchsorted(t_sorted, common, "right")
    pairs = []
    ratio_sq = ratio * ratio
    for a0, a1, b0, b1 in zip(q_lo, q_hi, t_lo, t_hi, strict=True):
        qi = q_order[a0:a1]
        ti = t_order[b0:b1]
        # Unit vectors: squared distance = 2 - 2 cos.
        sim = query[qi] @ train[ti].T
        best = np.argmax(sim, axis=1)
        best_sim = sim[np.arange(len(qi)), best]
        keep = np.ones(len(qi), bool)
        if len(ti) > 1:
            sim[np.arange(len(qi)), best] = -np.inf
            second = sim.max(axis=1)
            keep &= (2.0 - 2.0 * best_sim) < ratio_sq * (2.0 - 2.0 * second)
            sim[np.arange(len(qi)), best] = best_sim
        if mutual:
            keep &= np.argmax(sim, axis=0)[best] == np.arange(len(qi))
        if keep.any():
            pairs.append(np.column_stack([qi[keep], ti[best[keep]]]))
    if not pairs:
        return np.zeros((0, 2), np.int64)
    return np.concatenate(pairs).astype(np.int64)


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
