"""Two-view verification: the epipolar model holds where the paper's homography does not.

Synthetic scenes with known correspondences: a deep, non-planar scene seen from two standpoints
(a statue or a facade with depth, the case issue 11 reports), pure outliers (what a wrong place's
tentative matches look like), and a plane (where both models hold).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.core.verify import verify_epipolar, verify_homography

K = np.array([[800.0, 0.0, 512.0], [0.0, 800.0, 384.0], [0.0, 0.0, 1.0]])


def _project(X: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    x = (K @ (X @ R.T + t).T).T
    return x[:, :2] / x[:, 2:]


def _two_views(points: np.ndarray, outliers: int, seed: int):
    """Projections of ``points`` into a reference camera and one 1.5 units to the side turned
    back towards the scene, plus ``outliers`` random pairs; (query_xy, train_xy, pairs, true)."""
    rng = np.random.default_rng(seed)
    R = cv2.Rodrigues(np.array([0.0, -0.25, 0.02]))[0]
    a = _project(points, np.eye(3), np.zeros(3)) + rng.normal(0, 0.3, (len(points), 2))
    b = _project(points, R, np.array([1.5, 0.0, 0.3])) + rng.normal(0, 0.3, (len(points), 2))
    a = np.vstack([a, rng.uniform([0, 0], [1024, 768], (outliers, 2))])
    b = np.vstack([b, rng.uniform([0, 0], [1024, 768], (outliers, 2))])
    n = len(a)
    pairs = np.column_stack([np.arange(n), rng.permutation(n)])
    # The true pairs are the first len(points) rows of both arrays.
    pairs[: len(points), 1] = np.arange(len(points))
    return a, b, pairs, np.arange(n) < len(points)


def _deep_scene(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n), rng.uniform(4.0, 12.0, n)]
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_epipolar_keeps_the_true_matches_of_a_deep_scene_that_a_homography_loses(seed):
    query_xy, train_xy, pairs, true = _two_views(_deep_scene(200, seed), outliers=150, seed=seed)
    epipolar = verify_epipolar(query_xy, train_xy, pairs, ransac_px=1.5, seed=seed)
    found = set(map(tuple, epipolar.inlier_pairs.tolist()))
    truth = set(map(tuple, pairs[true].tolist()))
    assert len(found & truth) >= 0.95 * len(truth)
    # An outlier passes only by landing within 1.5 px of its epipolar line.
    assert len(found - truth) <= 0.1 * (~true).sum()
    homography = verify_homography(query_xy, train_xy, pairs, ransac_px=4.0, seed=seed)
    assert homography.inliers < 0.5 * len(truth) < epipolar.inliers
    assert epipolar.matches == len(pairs)
    assert epipolar.inlier_ratio == pytest.approx(epipolar.inliers / len(pairs))


def test_random_matches_stay_below_the_acceptance_floor_of_the_default():
    """What chance agreement scores: uniformly random tentative matches. The default needs 15
    inliers, and 1.5x a rival place's; 100 random matches reach 14 at the most here."""
    from app.core.localize import LocalizeConfig

    rng = np.random.default_rng(5)
    counts = []
    for seed in range(10):
        a = rng.uniform(0, 1024, (100, 2))
        b = rng.uniform(0, 768, (100, 2))
        pairs = np.column_stack([np.arange(100), np.arange(100)])
        counts.append(verify_epipolar(a, b, pairs, seed=seed).inliers)
    assert max(counts) < LocalizeConfig().min_inliers


def test_a_plane_verifies_under_both_models():
    rng = np.random.default_rng(3)
    plane = np.column_stack(
        [rng.uniform(-2, 2, 200), rng.uniform(-1.5, 1.5, 200), np.full(200, 6.0)]
    )
    query_xy, train_xy, pairs, true = _two_views(plane, outliers=50, seed=3)
    for check in (
        verify_epipolar(query_xy, train_xy, pairs, seed=0),
        verify_homography(query_xy, train_xy, pairs, seed=0),
    ):
        assert check.inliers >= 0.95 * true.sum()


def test_too_few_matches_skip_ransac_and_the_answer_is_deterministic():
    query_xy, train_xy, pairs, _ = _two_views(_deep_scene(60, 4), outliers=20, seed=4)
    assert verify_epipolar(query_xy, train_xy, pairs[:7]).inliers == 0
    assert verify_epipolar(query_xy, train_xy, pairs, min_matches=100).inliers == 0
    first = verify_epipolar(query_xy, train_xy, pairs, seed=9)
    again = verify_epipolar(query_xy, train_xy, pairs, seed=9)
    np.testing.assert_array_equal(first.inlier_pairs, again.inlier_pairs)
