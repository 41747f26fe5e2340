"""solve_milp's incumbent callback (every improving solution reported, a stop honoured) and its
deadline."""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from app.core.milp import solve_milp


def _geometric_cover(seed: int) -> sp.csr_matrix:
    rng = np.random.default_rng(seed)
    points = rng.random((150, 2))
    distance = np.linalg.norm(points[:, None] - points[None], axis=2)
    adjacency = sp.csr_matrix(((distance < 0.15) & (distance > 0)).astype(float))
    keep = np.flatnonzero(np.diff(adjacency.indptr) > 0)
    return sp.csr_matrix(adjacency[keep][:, keep])


def test_incumbents_are_feasible_improving_and_a_stop_returns_the_last() -> None:
    matrix = _geometric_cover(0)
    n = matrix.shape[0]
    full = solve_milp(np.ones(n), matrix, np.ones(n))
    seen: list[np.ndarray] = []

    def record(x: np.ndarray) -> bool:
        seen.append(x.copy())
        return False

    again = solve_milp(np.ones(n), matrix, np.ones(n), on_incumbent=record)
    assert again.optimal and again.objective == full.objective
    objectives = [float(x.sum()) for x in seen]
    assert objectives == sorted(objectives, reverse=True) and objectives[-1] == full.objective
    assert all((matrix @ (x > 0.5) >= 1).all() for x in seen)

    stopped_at: list[float] = []

    def stop_at_second(x: np.ndarray) -> bool:
        stopped_at.append(float(x.sum()))
        return len(stopped_at) == 2

    stopped = solve_milp(np.ones(n), matrix, np.ones(n), on_incumbent=stop_at_second)
    assert len(stopped_at) == 2 and stopped.objective == stopped_at[1]
    # stopped before the proof, with a valid bound
    assert stopped.objective >= full.objective and stopped.status != "Optimal"
    assert not stopped.optimal and stopped.lower_bound <= full.objective


def test_deadline_stops_the_solver_whatever_its_own_time_limit() -> None:
    # HiGHS 1.16 overran its own 60 s limit by up to 13 s on a 6k-image keyframe ILP (in its
    # root node); ``deadline`` is enforced at HiGHS's interrupt checks instead. A deadline
    # already passed stops it at the first check; without one it runs for seconds.
    rng = np.random.default_rng(7)
    points = rng.random((2500, 2))
    close = np.linalg.norm(points[:, None] - points[None], axis=2) < np.sqrt(30 / (np.pi * 2500))
    pairs = np.argwhere(close)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    n = points.shape[0]
    matrix = sp.csr_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    keep = np.flatnonzero(np.diff(matrix.indptr) >= 2)
    matrix = sp.csr_matrix(matrix[keep][:, keep])
    n = matrix.shape[0]
    started = time.perf_counter()
    solution = solve_milp(np.ones(n), matrix, np.full(n, 2.0), time_limit=100.0, deadline=started)
    assert time.perf_counter() - started < 1.5
    assert not solution.optimal and solution.status == "Interrupted by user"
    if solution.x is not None:  # whatever was found is feasible, and the bound is below it
        assert np.all(matrix @ (solution.x > 0.5) >= 2)
        assert solution.lower_bound <= solution.x.round().sum() + 1e-6
    started = time.perf_counter()
    longer = solve_milp(np.ones(n), matrix, np.full(n, 2.0), time_limit=2.0)
    assert time.perf_counter() - started > 1.5 and longer.status == "Time limit reached"
