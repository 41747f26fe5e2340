"""solve_milp's incumbent callback: every improving solution reported, and a stop honoured."""

from __future__ import annotations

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
