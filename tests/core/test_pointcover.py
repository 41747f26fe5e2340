"""Point-cloud reduction (Park et al. Eq. (2)-(5), Li et al.'s greedy) against brute force."""

from __future__ import annotations

import heapq
import itertools
import math
import time

import numpy as np
import pytest
import scipy.sparse as sp

from app.core import pointcover
from app.core.errors import InputError
from app.core.pointcover import cell_visibility_matrix, min_point_cover, visibility_matrix
from app.core.sfm_io import Camera, ModelImage, SfmModel
from app.core.warmup import warm_up_kernels


def brute_force(A: np.ndarray, b: int, cost: np.ndarray, lam: float | None, W: float) -> float:
    """Optimum of Eq. (5) (hard constraints when ``lam`` is None) by enumerating all subsets."""
    n_points = A.shape[1]
    required = np.minimum(A.sum(axis=1), b)
    subsets = np.array(list(itertools.product([0, 1], repeat=n_points)), dtype=np.int64)
    coverage = subsets @ A.T  # (2^P, F)
    value = subsets @ cost + W * (coverage * (coverage - 1) // 2).sum(axis=1)
    shortfall = np.maximum(required - coverage, 0).sum(axis=1)
    value = np.where(shortfall == 0, value, np.inf) if lam is None else value + lam * shortfall
    return float(value.min())


def objective_of(A, b, cost, lam, W, selected) -> tuple[float, bool]:  # noqa: ANN001
    x = np.zeros(A.shape[1], dtype=np.int64)
    x[selected] = 1
    coverage = A @ x
    required = np.minimum(A.sum(axis=1), b)
    shortfall = np.maximum(required - coverage, 0)
    value = float(cost @ x + W * (coverage * (coverage - 1) // 2).sum())
    if lam is not None:
        value += lam * shortfall.sum()
    return value, bool(lam is not None or shortfall.sum() == 0)


VARIANTS = {
    "eq2": dict(weights="uniform", slack=None, cooccurrence=0.0),
    "eq3": dict(weights="visibility", slack=None, cooccurrence=0.0),
    "eq4": dict(weights="uniform", slack=None, cooccurrence=0.5),
    "eq4_visibility": dict(weights="visibility", slack=None, cooccurrence=1.0),
    "eq5": dict(weights="uniform", slack=2.0, cooccurrence=0.0),
    "eq5_visibility": dict(weights="visibility", slack=3.0, cooccurrence=0.0),
    "eq5_cooccurrence": dict(weights="uniform", slack=1.5, cooccurrence=0.25),
}


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_ilp_equals_brute_force_and_greedy_is_feasible(variant: str) -> None:
    options = VARIANTS[variant]
    rng = np.random.default_rng(sorted(VARIANTS).index(variant))
    for _ in range(12):
        n_images, n_points = int(rng.integers(2, 8)), int(rng.integers(4, 14))
        A = (rng.random((n_images, n_points)) < rng.uniform(0.2, 0.7)).astype(np.int64)
        A[:, rng.integers(0, n_points)] = 1  # a point every image sees: a real tie-break
        b = int(rng.integers(1, 5))
        counts = A.sum(axis=0)
        cost = np.ones(n_points) if options["weights"] == "uniform" else counts.max() - counts
        optimum = brute_force(A, b, cost.astype(float), options["slack"], options["cooccurrence"])
        for method in ("ilp", "greedy"):
            cover = min_point_cover(sp.csr_matrix(A), min_points=b, method=method, **options)
            value, feasible = objective_of(
                A, b, cost, options["slack"], options["cooccurrence"], cover.selected
            )
            assert feasible, (method, A, b)
            assert cover.objective == pytest.approx(value)
            assert cover.lower_bound <= optimum + 1e-9
            assert value >= optimum - 1e-9
            if method == "ilp":
                assert value == pytest.approx(optimum), (A, b)
                assert cover.optimal
            elif cover.optimal:
                assert value == pytest.approx(optimum)


def test_capped_images_keep_all_their_points() -> None:
    A = np.array([[1, 1, 0, 0, 0, 0], [0, 0, 1, 1, 1, 1], [0, 0, 0, 0, 0, 0]])
    for method in ("greedy", "ilp"):
        cover = min_point_cover(sp.csr_matrix(A), min_points=3, method=method)
        assert {0, 1} <= set(cover.selected.tolist())  # image 0 sees only 2 < 3 points
        assert cover.images_capped == 2 and cover.images_without_points == 1
        assert cover.images_satisfied == 3 and cover.size == 5


def test_zero_cost_points_do_not_pad_the_eq3_solution() -> None:
    # Points 0 and 1 are seen by every image: q_max - q_i = 0 for both.
    A = np.array([[1, 1, 1, 0], [1, 1, 0, 1], [1, 1, 1, 1]])
    cover = min_point_cover(sp.csr_matrix(A), min_points=1, method="ilp", weights="visibility")
    assert cover.size == 1 and cover.objective == 0 and cover.optimal


def test_every_output_is_irredundant_and_satisfies_its_constraints() -> None:
    rng = np.random.default_rng(7)
    A = sp.random(40, 200, density=0.08, random_state=rng, format="csr")
    A.data[:] = 1
    required = np.minimum(np.diff(A.indptr), 3)
    for method in ("greedy", "ilp"):
        cover = min_point_cover(A, min_points=3, method=method, time_limit=5)
        x = np.zeros(A.shape[1], dtype=np.int64)
        x[cover.selected] = 1
        coverage = A @ x
        assert np.all(coverage >= required)
        for column in cover.selected:  # no selected point can be dropped
            rows = A[:, column].nonzero()[0]
            assert np.any(coverage[rows] <= required[rows])
        assert cover.lower_bound <= cover.size


def reference_greedy(A: np.ndarray, required: np.ndarray, cost: np.ndarray) -> set[int]:
    """Plain (eager) greedy of Li et al.: full recount of gain / cost before every pick."""
    deficit = required.copy()
    chosen: set[int] = set()
    while deficit.any():
        gain = ((deficit > 0)[:, None] * A).sum(axis=0).astype(float)
        gain[list(chosen)] = 0
        ratio = np.where(gain > 0, gain / cost, 0)
        best = int(np.argmax(ratio))
        chosen.add(best)
        deficit = np.maximum(deficit - A[:, best], 0)
    return chosen


def test_lazy_greedy_matches_the_eager_greedy() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        A = (rng.random((30, 150)) < 0.1).astype(np.int64)
        cost = rng.uniform(1.0, 2.0, 150)  # distinct ratios: the greedy run is unique
        required = np.minimum(A.sum(axis=1), 4)
        problem = pointcover.point_cover_problem(sp.csr_matrix(A), min_points=4, weights=cost)
        lazy = set(np.flatnonzero(pointcover._greedy(problem)).tolist())
        assert lazy == reference_greedy(A, required, cost)


def reference_lazy_greedy(
    A: np.ndarray,
    required: np.ndarray,
    cost: np.ndarray,
    weight: float,
    lam: float | None,
    start: set[int] = frozenset(),
) -> set[int]:
    """Li et al.'s lazy greedy in plain Python (heapq): priority gain / (c_i + W sum_f c_f), the
    highest first and the lowest point index among equal priorities; Eq. (5): only while
    gain / cost > 1 / lambda."""
    n_images, n_points = A.shape
    images = [np.flatnonzero(A[:, i]).tolist() for i in range(n_points)]
    coverage = [sum(A[f, i] for i in start) for f in range(n_images)]
    deficit = [max(int(r) - c, 0) for r, c in zip(required, coverage, strict=True)]
    threshold = 0.0 if lam is None else 1.0 / lam

    def priority(i: int) -> float:
        gain = sum(1 for f in images[i] if deficit[f] > 0)
        if gain == 0:
            return 0.0
        marginal = float(cost[i])
        if weight:
            marginal += weight * sum(coverage[f] for f in images[i])
        return gain / marginal if marginal > 0 else math.inf

    heap = [(-priority(i), i) for i in range(n_points) if images[i] and i not in start]
    heap = [entry for entry in heap if -entry[0] > threshold]
    heapq.heapify(heap)
    chosen = set(start)
    while heap and (lam is not None or any(deficit)):
        _, i = heapq.heappop(heap)
        value = priority(i)
        if value <= threshold:
            continue
        if heap and (-value, i) > heap[0]:  # another stale priority may still be higher
            heapq.heappush(heap, (-value, i))
            continue
        chosen.add(i)
        for f in images[i]:
            coverage[f] += 1
            deficit[f] = max(deficit[f] - 1, 0)
    return chosen


GREEDY_VARIANTS = [
    dict(weights="uniform", slack=None, cooccurrence=0.0),
    dict(weights="visibility", slack=None, cooccurrence=0.0),
    dict(weights="uniform", slack=1.5, cooccurrence=0.0),
    dict(weights="visibility", slack=4.0, cooccurrence=0.0),
    dict(weights="uniform", slack=None, cooccurrence=0.3),
    dict(weights="visibility", slack=6.0, cooccurrence=0.5),
]


@pytest.mark.parametrize("options", GREEDY_VARIANTS, ids=lambda o: "-".join(map(str, o.values())))
def test_numba_greedy_equals_the_reference_lazy_greedy(options: dict) -> None:
    rng = np.random.default_rng(17)
    for trial in range(25):
        n_images, n_points = int(rng.integers(2, 12)), int(rng.integers(5, 60))
        A = (rng.random((n_images, n_points)) < rng.uniform(0.1, 0.6)).astype(np.int64)
        b = int(rng.integers(1, 8))
        problem = pointcover.point_cover_problem(sp.csr_matrix(A), min_points=b, **options)
        start = set(rng.choice(n_points, size=trial % 3, replace=False).tolist())
        mask = np.zeros(n_points, dtype=bool)
        mask[list(start)] = True
        expected = reference_lazy_greedy(
            A, problem.required, problem.solver_cost, options["cooccurrence"], options["slack"],
            start,
        )  # fmt: skip
        got = pointcover._greedy(problem, start=mask if start else None)
        assert set(np.flatnonzero(got).tolist()) == expected, (A, b, start)


def test_greedy_with_more_priority_levels_than_points_equals_the_reference() -> None:
    from bench.street_scene import street_scene

    # Eq. (4) with a tiny W: nearly every re-evaluation lands on a new priority level, more
    # levels than points over the run, so the level tables are grown and rebuilt mid-run.
    visibility = street_scene(40, 1_500, seed=3).visibility
    problem = pointcover.point_cover_problem(
        visibility, min_points=200, weights="visibility", cooccurrence=0.01
    )
    expected = reference_lazy_greedy(
        visibility.toarray().astype(np.int64), problem.required, problem.solver_cost, 0.01, None
    )
    assert set(np.flatnonzero(pointcover._greedy(problem)).tolist()) == expected


def test_greedy_polled_for_a_stop_is_the_same_run(monkeypatch: pytest.MonkeyPatch) -> None:
    from bench.street_scene import street_scene

    visibility = street_scene(60, 3_000, seed=2).visibility
    problem = pointcover.point_cover_problem(visibility, min_points=10)
    whole = pointcover._greedy(problem)
    monkeypatch.setattr(pointcover, "_pops_per_poll", lambda problem: 7)  # resume many times
    polls = []
    chunked = pointcover._greedy(problem, should_stop=lambda: polls.append(1) and False)
    assert np.array_equal(whole, chunked) and len(polls) >= 5
    stopped = pointcover._greedy(problem, should_stop=lambda: True)
    assert 0 < stopped.sum() < whole.sum()


def test_prune_keeps_feasibility_never_grows_and_leaves_nothing_redundant() -> None:
    rng = np.random.default_rng(23)
    for trial in range(40):
        n_images, n_points = int(rng.integers(2, 15)), int(rng.integers(5, 80))
        A = (rng.random((n_images, n_points)) < rng.uniform(0.1, 0.6)).astype(np.int64)
        b = int(rng.integers(1, 6))
        problem = pointcover.point_cover_problem(
            sp.csr_matrix(A), min_points=b, slack=2.0 * (trial % 2)
        )
        given = rng.random(n_points) < rng.uniform(0.2, 1.0)
        removal_key = rng.random(n_points) if trial % 3 == 0 else None
        pruned = pointcover._prune(problem, given, removal_key=removal_key)
        assert not np.any(pruned & ~given)  # a subset of the input
        before, after = A @ given, A @ pruned
        assert np.all(after >= np.minimum(before, problem.required))  # no image falls short
        for i in np.flatnonzero(pruned):  # each kept point is needed by one of its images
            assert np.any(after[A[:, i] > 0] <= problem.required[A[:, i] > 0])


def test_aggregate_bound_is_the_lp_of_the_summed_constraint() -> None:
    from scipy.optimize import linprog

    rng = np.random.default_rng(5)
    for trial in range(20):
        A = (rng.random((8, 30)) < 0.3).astype(np.int64)
        lam = None if trial % 2 else 1.5
        weights = "visibility" if trial % 4 < 2 else "uniform"
        problem = pointcover.point_cover_problem(
            sp.csr_matrix(A), min_points=3, weights=weights, slack=lam
        )
        lengths, need = A.sum(axis=0), float(problem.required.sum())
        # min c x (+ lambda xi) s.t. lengths . x (+ xi) >= need, 0 <= x <= 1, 0 <= xi <= need
        c = np.append(problem.cost, lam if lam is not None else 0.0)
        row = -np.append(lengths, 1.0 if lam is not None else 0.0)
        bounds = [(0, 1)] * lengths.size + [(0, need)]
        lp = linprog(c, A_ub=row[None, :], b_ub=[-need], bounds=bounds, method="highs")
        assert pointcover._aggregate_bound(problem) == pytest.approx(lp.fun, abs=1e-9)


def test_transposed_pattern_matches_scipy() -> None:
    rng = np.random.default_rng(9)
    A = sp.random(50, 400, density=0.05, random_state=rng, format="csr")
    problem = pointcover.point_cover_problem(A, min_points=2)
    pointers, images = problem.columns
    csc = A.tocsc()
    csc.sort_indices()
    assert np.array_equal(pointers, csc.indptr) and np.array_equal(images, csc.indices)


def test_independent_blocks_and_duplicate_columns_are_solved_exactly() -> None:
    rng = np.random.default_rng(11)
    blocks = [(rng.random((4, 8)) < 0.5).astype(np.int64) for _ in range(2)]
    for block in blocks:
        block[:, 1] = block[:, 0]  # identical visibility: merged into one bounded variable
    A = sp.block_diag(blocks, format="csr")
    cover = min_point_cover(A, min_points=2, method="ilp")
    expected = sum(brute_force(b, 2, np.ones(8), None, 0.0) for b in blocks)
    assert cover.size == expected and cover.optimal
    assert cover.stats["groups"] < cover.stats["free_points"] + 1


def test_time_limit_returns_the_best_solution_with_its_bound() -> None:
    from bench.street_scene import street_scene

    visibility = street_scene(300, 30_000, seed=1).visibility
    warm_up_kernels()  # numba's first compile is no part of the solve (workers do it at start)
    started = time.perf_counter()
    cover = min_point_cover(visibility, min_points=40, method="ilp", time_limit=2.0)
    wall = time.perf_counter() - started
    x = np.zeros(visibility.shape[1], dtype=np.int64)
    x[cover.selected] = 1
    required = np.minimum(np.diff(visibility.indptr), 40)
    assert np.all(visibility @ x >= required)
    assert 0 < cover.lower_bound <= cover.size
    # The limit holds for the whole solve (LP, roundings, sub-MIP, MIP): issue 12 asks for
    # max(1.1 T, T + 2 s).
    assert wall <= 4.0, (wall, cover.stats)
    assert cover.status in pointcover.POINT_COVER_STATUSES
    assert cover.optimal == (cover.status == pointcover.STATUS_OPTIMAL)
    greedy = min_point_cover(visibility, min_points=40)
    assert cover.size <= greedy.size


def test_cooccurrence_model_too_large_is_refused() -> None:
    A = sp.csr_matrix(np.ones((5, 30), dtype=np.int64))
    with pytest.raises(InputError, match="auxiliary variables"):
        min_point_cover(A, min_points=2, method="ilp", cooccurrence=1.0, max_cooccurrence_terms=10)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(min_points=0), "min_points"),
        (dict(slack=-1.0), "slack"),
        (dict(cooccurrence=-0.5), "cooccurrence"),
        (dict(method="exact"), "method"),
        (dict(weights="popular"), "weights"),
        (dict(weights=np.ones(3)), "weights"),
        (dict(weights=-np.ones(4)), "weights"),
    ],
)
def test_bad_options_raise_input_error(kwargs: dict, field: str) -> None:
    with pytest.raises(InputError) as error:
        min_point_cover(sp.csr_matrix(np.ones((2, 4))), **kwargs)
    assert error.value.field == field


def test_visibility_matrix_rows_follow_image_ids_and_count_each_point_once() -> None:
    cameras = {1: Camera(1, "SIMPLE_PINHOLE", 100, 100, np.array([50.0, 50, 50]))}
    images = {
        i: ModelImage(i, f"im{i}.jpg", 1, np.array([1.0, 0, 0, 0]), np.zeros(3)) for i in (7, 3, 5)
    }
    obs_point = np.array([0, 0, 0, 1, 1, 2, 2])
    obs_image = np.array([3, 7, 7, 5, 7, 3, 5])
    model = SfmModel(
        cameras=cameras,
        images=images,
        point_ids=np.array([10, 11, 12]),
        xyz=np.zeros((3, 3)),
        rgb=np.zeros((3, 3), np.uint8),
        obs_point=obs_point,
        obs_image_id=obs_image,
        obs_keypoint=np.arange(7),
        obs_xy=np.zeros((7, 2)),
    )
    matrix, image_ids = visibility_matrix(model)
    assert image_ids.tolist() == [3, 5, 7]
    assert matrix.toarray().tolist() == [[1, 0, 1], [0, 1, 1], [1, 1, 0]]


@pytest.mark.parametrize("method", ["greedy", "ilp"])
def test_a_prebuilt_problem_solves_like_the_visibility_matrix(method: str) -> None:
    rng = np.random.default_rng(11)
    A = sp.csr_matrix((rng.random((7, 12)) < 0.45).astype(np.int64))
    for options in ({"min_points": 3}, {"min_points": 2, "weights": "visibility", "slack": 1.5}):
        problem = pointcover.point_cover_problem(A, **options)
        direct = min_point_cover(A, method=method, **options)
        prebuilt = min_point_cover(problem, method=method)
        assert prebuilt.selected.tolist() == direct.selected.tolist()
        assert (prebuilt.objective, prebuilt.min_points) == (direct.objective, direct.min_points)
        assert prebuilt.slack == direct.slack
        if method == "greedy":
            assert np.flatnonzero(problem.greedy()).tolist() == direct.selected.tolist()


def test_a_prebuilt_problem_refuses_its_own_options_again() -> None:
    problem = pointcover.point_cover_problem(sp.csr_matrix(np.ones((2, 4))), min_points=2)
    with pytest.raises(InputError) as error:
        min_point_cover(problem, min_points=3)
    assert error.value.field == "min_points"


def test_optimal_is_claimed_exactly_when_the_bound_proves_it() -> None:
    """`status` is "optimal" iff `optimal` is true, i.e. iff the lower bound meets the objective
    (a "time limit" status together with optimal: true, gap: 0 was reported, issue 12)."""
    rng = np.random.default_rng(11)
    for trial in range(12):
        A = sp.csr_matrix((rng.random((8, 14)) < 0.4).astype(np.float64))
        for method, limit in (("greedy", None), ("ilp", None), ("ilp", 0.01)):
            cover = min_point_cover(A, min_points=2, method=method, time_limit=limit)
            proved = cover.objective - cover.lower_bound <= 1e-6 * max(1.0, cover.objective)
            assert cover.status in pointcover.POINT_COVER_STATUSES, cover.status
            claimed = cover.status == pointcover.STATUS_OPTIMAL
            assert cover.optimal == proved == claimed, (trial, method, limit, cover.status)


def _model_with_observations(
    xy: np.ndarray, obs_image: np.ndarray, obs_point: np.ndarray, n_points: int | None = None
):
    """An SfmModel of images 1.. of 90 x 60 px observing points 0.. at ``xy``."""
    cameras = {1: Camera(1, "SIMPLE_PINHOLE", 90, 60, np.array([50.0, 45, 30]))}
    ids = sorted(set(obs_image.tolist()))
    images = {i: ModelImage(i, f"im{i}.jpg", 1, np.array([1.0, 0, 0, 0]), np.zeros(3)) for i in ids}
    n_points = int(obs_point.max()) + 1 if n_points is None else n_points
    return SfmModel(
        cameras=cameras,
        images=images,
        point_ids=np.arange(100, 100 + n_points),
        xyz=np.zeros((n_points, 3)),
        rgb=np.zeros((n_points, 3), np.uint8),
        obs_point=obs_point,
        obs_image_id=obs_image,
        obs_keypoint=np.arange(len(obs_point)),
        obs_xy=xy,
    )


def test_cell_visibility_puts_each_observation_in_its_cell() -> None:
    # 90 x 60 px cut 3 x 3: cells of 30 x 20 px; row f * 9 + 3 * y + x. The border pixel
    # (90, 60) belongs to the last cell.
    xy = np.array([[5.0, 5], [35, 5], [89, 59], [90, 60], [10, 45], [60, 30]])
    obs_image = np.array([1, 1, 1, 2, 2, 2])
    obs_point = np.array([0, 1, 2, 0, 3, 4])
    cells = cell_visibility_matrix(_model_with_observations(xy, obs_image, obs_point), 3)
    assert cells.shape == (18, 5)
    expected = np.zeros((18, 5), dtype=np.int64)
    for (x, y), image, point in zip(xy, obs_image, obs_point, strict=True):
        cell = min(int(y // 20), 2) * 3 + min(int(x // 30), 2)
        expected[(image - 1) * 9 + cell, point] = 1
    assert cells.toarray().tolist() == expected.tolist()


def _spread_instance(rng: np.random.Generator, n_images: int, n_points: int, grid: int):
    """Random observations of points in images; the visibility and cell matrices."""
    seen = rng.random((n_images, n_points)) < 0.6
    obs_image, obs_point = np.nonzero(seen)
    xy = rng.uniform(0, 1, (len(obs_image), 2)) * np.array([90.0, 60.0])
    model = _model_with_observations(xy, obs_image + 1, obs_point, n_points)
    visibility, _ = visibility_matrix(model)
    return visibility, cell_visibility_matrix(model, grid)


@pytest.mark.parametrize("weights", ["uniform", "visibility"])
def test_spread_cover_equals_brute_force_over_image_and_cell_rows(weights: str) -> None:
    """With cells every image sees min(b, visible) kept points and every cell
    min(ceil(b / g^2), visible in it); the ILP's optimum is the brute-force optimum of that
    stacked problem, the greedy's set is feasible for it, and the statistics count images."""
    rng = np.random.default_rng(5)
    for trial in range(10):
        grid = 2
        visibility, cells = _spread_instance(rng, int(rng.integers(2, 4)), 10, grid)
        b = int(rng.integers(2, 6))
        per_cell = math.ceil(b / grid**2)
        image_rows, cell_rows = visibility.toarray(), cells.toarray()
        counts = image_rows.sum(axis=0)
        cost = np.ones(10) if weights == "uniform" else (counts.max() - counts).astype(float)
        stacked = np.vstack([image_rows, cell_rows])
        need = np.concatenate(
            [np.minimum(image_rows.sum(1), b), np.minimum(cell_rows.sum(1), per_cell)]
        )
        subsets = np.array(list(itertools.product([0, 1], repeat=10)), dtype=np.int64)
        feasible = np.all(subsets @ stacked.T >= need, axis=1)
        optimum = float((subsets[feasible] @ cost).min())
        for method in ("ilp", "greedy"):
            cover = min_point_cover(
                visibility, min_points=b, method=method, weights=weights, cells=cells
            )
            x = np.zeros(10, dtype=np.int64)
            x[cover.selected] = 1
            assert np.all(stacked @ x >= need), (trial, method)
            assert cover.grid == grid and cover.images_total == image_rows.shape[0]
            assert cover.images_satisfied == image_rows.shape[0]
            assert cover.lower_bound <= optimum + 1e-9 <= cover.objective + 2e-9
            if method == "ilp":
                assert cover.objective == pytest.approx(optimum), trial


def test_spread_keeps_points_in_cells_the_plain_cover_leaves_empty() -> None:
    """One image sees 40 points: 36 in its left half, each also seen by two other images, and
    4 in its right half seen by it alone. The K-cover of the images (b = 4) takes four of the
    left points, which cover all three images at once; with 2 x 2 cells every cell of the first
    image keeps ceil(4 / 4) = 1 point, so its right half is covered too."""
    xy, obs_image, obs_point = [], [], []
    for point in range(40):
        left = point < 36
        x, y = (
            (10.0 + point % 6 * 6, 5.0 + point // 6 * 9) if left else (70.0, 10.0 + point % 4 * 12)
        )
        for image in (1, 2, 3) if left else (1,):
            xy.append((x, y))
            obs_image.append(image)
            obs_point.append(point)
    model = _model_with_observations(np.array(xy), np.array(obs_image), np.array(obs_point))
    visibility, _ = visibility_matrix(model)
    plain = min_point_cover(visibility, min_points=4)
    spread = min_point_cover(visibility, min_points=4, cells=cell_visibility_matrix(model, 2))
    assert all(p < 36 for p in plain.selected)
    right_half = {p for p in spread.selected if p >= 36}
    assert len(right_half) >= 1 and plain.size == 4
    cells = cell_visibility_matrix(model, 2).toarray()[:4]
    covered = cells[:, spread.selected].sum(axis=1)
    assert np.all(covered >= np.minimum(cells.sum(axis=1), 1))


def test_spread_refuses_cooccurrence_naming_the_grid() -> None:
    rng = np.random.default_rng(2)
    visibility, cells = _spread_instance(rng, 3, 8, 2)
    with pytest.raises(InputError) as error:
        min_point_cover(visibility, min_points=2, cooccurrence=0.5, cells=cells)
    assert error.value.field == "grid"
