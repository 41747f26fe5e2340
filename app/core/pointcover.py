"""Point-cloud reduction: the smallest point set every training image still sees b times.

Implements the K-cover greedy of Li, Snavely and Huttenlocher (ECCV 2010) and the exact
integer programs of Park et al. ("3D point cloud reduction using mixed-integer quadratic
programming"): Eq. (2) (unit cost), Eq. (3) (per-point weights, ``q_i = q_max - q_i`` from
visibility counts, Sec. 4), Eq. (4) (pairwise co-occurrence penalty ``Q_ij = W * #images seeing
both``) and Eq. (5) (integer slack per image with weight lambda). ``A`` is the (F, P) images x
points visibility matrix; image f needs ``r_f = min(b, visible_f)`` selected points (an image that
sees fewer than b points needs all of them: it is "capped").

The quadratic term of Eq. (4) is linearized exactly and sparsely: since
``sum_{i<j} Q_ij x_i x_j = W * sum_f C(c_f, 2)`` with ``c_f = (A x)_f`` the coverage of image f,
the penalty is a separable convex function of each image's coverage; it becomes unit variables
``u_fk in [0, 1]`` with increasing marginal costs ``W (k - 1)`` and one row per image
``A_f x <= sum_k u_fk``. That needs one auxiliary variable per observation instead of one per
co-observed pair (the ``y_ij >= x_i + x_j - 1`` linearization), and is refused with an
:class:`InputError` above ``max_cooccurrence_terms``.

Spread (our addition, not in either paper): with a ``grid`` g > 1 each image is also cut into
g x g cells, and every cell of every image becomes one more covering row that needs
``min(ceil(b / g^2), visible in the cell)`` selected points (:func:`cell_visibility_matrix`).
The problem stays a K-cover (rows with their own requirements), solved by the same greedy and
ILP; every image still sees ``min(b, visible_f)`` points, and now spread over its frame. Why:
a K-cover of the images alone keeps the points of the longest tracks, which gather on the
most-photographed part of a facade, and a pose from such a narrow, nearly planar set leaves the
focal length and the distance along the optical axis loose (docs/pointcover.md, "Spread").

At scale (Dubrovnik6K: 6,044 images, 1.9M points) the ILP is solved exactly as far as time
allows: exact reductions first (points forced by capped or tight images are fixed; points with
identical visibility become one integer variable bounded by their count; satisfied and duplicate
image rows are dropped; independent components are solved apart), then the LP relaxation by
interior point (the proven bound), an LP-guided primal (rounding, greedy repair, removal of
redundant points, and a sub-MIP over the LP's fractional variables), then the full MIP
warm-started from the best primal under ``time_limit`` / ``mip_gap``. The result always carries
the proven lower bound; ``optimal`` is set only when the bound proves it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numba
import numpy as np
import scipy.sparse as sp
from numba.cpython.unsafe.numbers import trailing_zeros
from scipy.sparse.csgraph import connected_components

from app.core.errors import InputError
from app.core.milp import solve_milp

METHODS = ("greedy", "ilp")
WEIGHTS = ("uniform", "visibility")
# Eq. (4) needs one auxiliary variable per (image, possible coverage unit) = per observation of
# the reduced problem; beyond this the MIP would not fit the memory/time a user expects.
DEFAULT_MAX_COOCCURRENCE_TERMS = 2_000_000
# Sub-problems this small go straight to the exact MIP (no LP-fixing heuristic needed).
_SMALL_PROBLEM_COLUMNS = 20_000
# Beyond this many merged columns the full MIP is not attempted: HiGHS would spend any sensible
# time limit in presolve and the root LP. The sub-MIP around the LP optimum gets the time instead.
_FULL_MIP_MAX_GROUPS = 300_000
# Column generation certifies its bound from the duals (any y >= 0 gives one), so the restricted
# LPs need no tight interior-point tolerance; a looser one saves iterations.
_CG_IPM_OPTIONS: dict[str, object] = {"ipm_optimality_tolerance": 1e-6}
# Share of the time limit the LP may take, leaving the rest to the LP-guided primal and MIP.
_LP_TIME_SHARE = 0.6

Progress = Callable[[float, str], None] | None
ShouldStop = Callable[[], bool] | None


@dataclass
class PointCover:
    """Result of :func:`min_point_cover`.

    ``selected`` (S,) sorted column indices into the visibility matrix. ``objective`` is the
    value of the chosen equation (point costs + ``lambda * total_slack`` + co-occurrence
    penalty); ``lower_bound`` a proven lower bound on its optimum; ``optimal`` is true only when
    the bound proves the objective optimal.
    """

    selected: np.ndarray
    method: str
    min_points: int
    objective: float
    lower_bound: float
    optimal: bool
    points_total: int
    images_total: int
    images_satisfied: int
    images_capped: int
    images_without_points: int
    total_slack: int
    runtime_s: float
    weights: str = "uniform"
    slack: float | None = None
    cooccurrence: float = 0.0
    lp_bound: float | None = None
    status: str = ""
    stats: dict = field(default_factory=dict)
    grid: int = 1

    @property
    def size(self) -> int:
        return int(self.selected.shape[0])

    @property
    def gap(self) -> float:
        """Relative gap between the objective and the proven bound (0 when optimal)."""
        if not math.isfinite(self.lower_bound):
            return math.inf
        return max(0.0, self.objective - self.lower_bound) / max(abs(self.objective), 1e-12)

    def to_dict(self, point_ids: np.ndarray) -> dict:
        """The JSON ``slimloc reduce-points`` prints; ``selected_points`` are model point ids."""
        ids = np.asarray(point_ids)[self.selected]
        return {
            "selected_points": [int(i) for i in ids],
            "size": self.size,
            "points_total": self.points_total,
            "min_points": self.min_points,
            "grid": self.grid,
            "method": self.method,
            "weights": self.weights,
            "slack": self.slack,
            "cooccurrence": self.cooccurrence,
            "objective": _json_number(self.objective),
            "lower_bound": _json_number(self.lower_bound),
            "lp_bound": _json_number(self.lp_bound),
            "gap": _json_number(self.gap),
            "optimal": self.optimal,
            "status": self.status,
            "images_total": self.images_total,
            "images_satisfied": self.images_satisfied,
            "images_capped": self.images_capped,
            "images_without_points": self.images_without_points,
            "total_slack": self.total_slack,
            "runtime_s": round(self.runtime_s, 4),
            "stats": self.stats,
        }


def _json_number(value: float | None) -> float | None:
    if value is None or not math.isfinite(value):
        return None
    return round(float(value), 6)


def visibility_matrix(model) -> tuple[sp.csr_matrix, np.ndarray]:  # noqa: ANN001 - SfmModel
    """The (F, P) images x points incidence matrix ``A`` of Park et al. Eq. (1), CSR uint8.

    Rows follow ``image_ids`` (F,) (increasing ids, every image of the model, observed or not);
    columns follow ``model.point_ids``. Built from the observation arrays in one sparse call.
    """
    image_ids = model.image_ids()
    rows = np.searchsorted(image_ids, model.obs_image_id)
    matrix = sp.csr_matrix(
        (np.ones(model.num_observations, dtype=np.uint8), (rows, model.obs_point)),
        shape=(image_ids.size, model.num_points),
    )
    matrix.sum_duplicates()
    matrix.data[:] = 1  # a point observed twice in one image still counts once
    return matrix, image_ids


MAX_GRID = 8  # 64 cells per image: beyond that a cell holds a handful of features


def cell_visibility_matrix(model, grid: int) -> sp.csr_matrix:  # noqa: ANN001 - SfmModel
    """The (F g^2, P) cells x points incidence matrix: row ``f g^2 + g y + x`` holds the points
    image f observes in cell (x, y) of its frame cut into ``grid`` x ``grid`` equal cells.

    Images follow :func:`visibility_matrix`'s rows; an observation's cell comes from its pixel
    position and its camera's width and height (positions on the border go to the last cell).
    """
    image_ids = model.image_ids()
    rows = np.searchsorted(image_ids, model.obs_image_id)
    sizes = np.array(
        [
            (model.cameras[model.images[int(i)].camera_id].width,
             model.cameras[model.images[int(i)].camera_id].height)
            for i in image_ids
        ],
        dtype=np.float64,
    ).reshape(-1, 2)  # fmt: skip
    xy = np.asarray(model.obs_xy, dtype=np.float64)
    cell = np.clip(np.floor(xy / sizes[rows] * grid).astype(np.int64), 0, grid - 1)
    cell_rows = rows * grid * grid + cell[:, 1] * grid + cell[:, 0]
    matrix = sp.csr_matrix(
        (np.ones(model.num_observations, dtype=np.uint8), (cell_rows, model.obs_point)),
        shape=(image_ids.size * grid * grid, model.num_points),
    )
    matrix.sum_duplicates()
    matrix.data[:] = 1
    return matrix


def min_point_cover(
    visibility: sp.spmatrix | PointCoverProblem,
    *,
    min_points: int | None = None,
    method: str = "greedy",
    weights: str | np.ndarray | None = None,
    slack: float | None = None,
    cooccurrence: float | None = None,
    cells: sp.spmatrix | None = None,
    time_limit: float | None = None,
    mip_gap: float = 1e-4,
    should_stop: ShouldStop = None,
    progress: Progress = None,
    max_cooccurrence_terms: int = DEFAULT_MAX_COOCCURRENCE_TERMS,
) -> PointCover:
    """Select points so every image sees ``min(min_points, visible)`` of them (Park et al.).

    ``visibility`` (F, P) images x points, or a :class:`PointCoverProblem` built before by
    :func:`point_cover_problem` (then ``min_points``, ``weights``, ``slack`` and
    ``cooccurrence`` are the problem's and must not be given again). ``method``: "greedy"
    (Li et al., lazy, gain per cost) or "ilp" (Eq. (2)-(5) solved by HiGHS). ``weights``:
    "uniform" (Eq. (2), the default), "visibility" (Eq. (3) with ``q_i = q_max - q_i``) or a
    (P,) array of non-negative costs. ``min_points``: b (default 20). ``slack``: lambda of
    Eq. (5) (None: hard constraints). ``cooccurrence``: W of Eq. (4) (default 0). ``cells``:
    :func:`cell_visibility_matrix` of the same model for the spread rows (module docstring;
    None: the papers' problem). ``time_limit`` bounds the ILP; when reached, the best solution
    and its bound are returned.
    """
    started = time.perf_counter()
    _validate_solve_options(method, time_limit, mip_gap)
    if isinstance(visibility, PointCoverProblem):
        given = {"min_points": min_points, "weights": weights, "slack": slack,
                 "cooccurrence": cooccurrence, "cells": cells}  # fmt: skip
        for name, value in given.items():
            if value is not None:
                raise InputError(
                    "is set by the PointCoverProblem; build another problem to change it",
                    field=name,
                )
        problem = visibility
    else:
        problem = point_cover_problem(
            visibility,
            min_points=20 if min_points is None else min_points,
            weights="uniform" if weights is None else weights,
            slack=slack,
            cooccurrence=0.0 if cooccurrence is None else cooccurrence,
            cells=cells,
        )
    n_images, n_points = problem.n_images, problem.n_points
    _report(progress, 0.0, "start")
    if method == "greedy":
        selected = problem.greedy(should_stop=should_stop)
        bound = _aggregate_bound(problem)
        status = STATUS_STOPPED if _stopped(should_stop) else STATUS_GREEDY
        lp_bound = None
        stats: dict = {}
    else:
        outcome = _solve_ilp(
            problem,
            time_limit=time_limit,
            mip_gap=mip_gap,
            should_stop=should_stop,
            progress=progress,
            max_cooccurrence_terms=max_cooccurrence_terms,
            started=started,
        )
        selected, bound, status, lp_bound, stats = outcome
    _report(progress, 1.0, "done")
    coverage = problem.coverage(selected)
    objective = problem.objective(selected, coverage)
    bound = problem.round_bound(min(bound, objective))
    optimal = objective - bound <= 1e-6 * max(1.0, abs(objective))
    status = _final_status(status, optimal)
    shortfall = np.maximum(problem.required - coverage, 0)
    image_shortfall = shortfall[:n_images]
    visible = np.diff(problem.indptr)[:n_images]
    return PointCover(
        selected=np.flatnonzero(selected),
        method=method,
        min_points=problem.min_points,
        objective=objective,
        lower_bound=bound,
        optimal=bool(optimal),
        points_total=int(n_points),
        images_total=int(n_images),
        images_satisfied=int(np.count_nonzero(image_shortfall == 0)),
        images_capped=int(np.count_nonzero(visible < problem.min_points)),
        images_without_points=int(np.count_nonzero(visible == 0)),
        total_slack=int(shortfall.sum()),
        runtime_s=time.perf_counter() - started,
        weights=problem.weight_name,
        slack=None if problem.slack is None else float(problem.slack),
        cooccurrence=problem.cooccurrence,
        lp_bound=None if lp_bound is None else problem.round_bound(max(lp_bound, 0.0)),
        status=status,
        stats=stats,
        grid=problem.grid,
    )


# The ``status`` values of a PointCover (docs/pointcover.md):
STATUS_OPTIMAL = "optimal"  # the lower bound proves the selection optimal; `optimal` is true
STATUS_WITHIN_GAP = "within mip_gap"  # HiGHS stopped at the relative gap mip_gap, no proof
STATUS_TIME_LIMIT = "time limit"  # the time limit ended the solve before a proof
STATUS_MIP_SKIPPED = "lp bound (full MIP skipped: too large)"  # LP-guided primal, LP bound
STATUS_STOPPED = "stopped"  # should_stop() turned true
STATUS_GREEDY = "greedy"  # method "greedy", not proven optimal by its bound
POINT_COVER_STATUSES = (
    STATUS_OPTIMAL, STATUS_WITHIN_GAP, STATUS_TIME_LIMIT, STATUS_MIP_SKIPPED, STATUS_STOPPED,
    STATUS_GREEDY,
)  # fmt: skip


def _final_status(status: str, optimal: bool) -> str:
    """The status a result reports: "optimal" exactly when its bound proves it (whichever
    phase found the selection); a solver's "optimal" without that proof is a gap stop."""
    if optimal:
        return STATUS_OPTIMAL
    if status.startswith(STATUS_OPTIMAL):
        return STATUS_WITHIN_GAP
    return status


# ---------------------------------------------------------------------------------------------
# Validation and the problem data


def _visibility_pattern(visibility: sp.spmatrix) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """The 0/1 pattern of ``visibility``: (F + 1,) row pointers, (nnz,) point indices sorted
    within each image (scipy's int32 or int64), and the (F, P) shape.

    A canonical CSR input without stored zeros (what :func:`visibility_matrix` returns) is used
    as it is: no scipy matrix is built on the greedy path, whose run is microseconds on small
    models. Anything else is converted (duplicates summed, zeros dropped, indices sorted).
    """
    if not (sp.issparse(visibility) and visibility.format == "csr"):
        if not sp.issparse(visibility):
            visibility = np.asarray(visibility)
        visibility = sp.csr_matrix(visibility)
    if not (visibility.has_canonical_format and visibility.data.all()):
        visibility = sp.csr_matrix(visibility, copy=True)
        visibility.sum_duplicates()
        visibility.eliminate_zeros()
        visibility.sort_indices()
    shape = (int(visibility.shape[0]), int(visibility.shape[1]))
    # int32 or int64 as scipy chose: the kernels read them, no copy is made.
    return visibility.indptr, visibility.indices, shape


def _validate_problem_options(min_points, slack, cooccurrence) -> None:  # noqa: ANN001
    if isinstance(min_points, bool) or int(min_points) != min_points or min_points < 1:
        raise InputError(f"must be an integer >= 1, got {min_points}", field="min_points")
    if slack is not None and not (math.isfinite(slack) and slack >= 0):
        raise InputError(f"lambda must be a finite number >= 0, got {slack}", field="slack")
    if not (math.isfinite(cooccurrence) and cooccurrence >= 0):
        raise InputError(
            f"W must be a finite number >= 0, got {cooccurrence}", field="cooccurrence"
        )


def _validate_solve_options(method, time_limit, mip_gap) -> None:  # noqa: ANN001
    if method not in METHODS:
        raise InputError(f"must be one of {', '.join(METHODS)}, got {method!r}", field="method")
    if time_limit is not None and not (time_limit > 0):
        raise InputError(f"must be > 0 seconds, got {time_limit}", field="time_limit")
    if not (0 <= mip_gap < 1):
        raise InputError(f"must be in [0, 1), got {mip_gap}", field="mip_gap")


def _point_costs(
    indices: np.ndarray, n_points: int, weights: str | np.ndarray
) -> tuple[np.ndarray, str]:
    if isinstance(weights, str):
        if weights == "uniform":
            return np.ones(n_points), "uniform"
        if weights == "visibility":
            # Sec. 4 of Park et al.: q_i = q_max - q_i, q_i = number of images seeing point i.
            counts = np.bincount(indices, minlength=n_points).astype(np.float64)
            q_max = counts.max() if n_points else 0.0
            return q_max - counts, "visibility"
        raise InputError(
            f"must be one of {', '.join(WEIGHTS)} or an array of costs, got {weights!r}",
            field="weights",
        )
    cost = np.asarray(weights, dtype=np.float64).reshape(-1)
    if cost.shape != (n_points,):
        raise InputError(
            f"expected one cost per point ({n_points}), got {cost.size}", field="weights"
        )
    if not np.all(np.isfinite(cost)) or np.any(cost < 0):
        raise InputError("costs must be finite and >= 0", field="weights")
    return cost, "custom"


def _tie_broken(cost: np.ndarray, weight_name: str) -> np.ndarray:
    """Costs the solvers see: zero-cost points get a tie-breaking epsilon.

    With ``q_i = q_max - q_i`` the most visible points cost nothing, and an optimum of Eq. (3)
    could carry any number of them. Adding ``eps = 1 / (P + 1)`` to every cost keeps the
    optimum of Eq. (3) (costs are integers, and ``eps * P < 1``) and among its optima picks the
    one with the fewest points. Custom costs get the same treatment scaled to their smallest
    positive value.
    """
    if weight_name == "uniform" or cost.size == 0 or cost.min() > 0:
        return cost
    positive = cost[cost > 0]
    unit = 1.0 if weight_name == "visibility" or positive.size == 0 else float(positive.min())
    return cost + unit / (cost.size + 1)


def point_cover_problem(
    visibility: sp.spmatrix,
    *,
    min_points: int = 20,
    weights: str | np.ndarray = "uniform",
    slack: float | None = None,
    cooccurrence: float = 0.0,
    cells: sp.spmatrix | None = None,
) -> PointCoverProblem:
    """The covering problem of Park et al. Eq. (2)-(5) for ``visibility`` (F, P), ready to solve.

    The instance half of :func:`min_point_cover` (what ``multiset_multicover``'s
    ``GreedyCoverInstance`` + ``add_multiset`` is to its ``cover``): the 0/1 pattern, the
    requirements ``r_f = min(b, visible_f)``, the costs (Eq. (2)/(3)) and the per-point image
    lists the greedy walks, all built here. ``min_point_cover(problem, ...)`` and
    :meth:`PointCoverProblem.greedy` then only solve. ``cells`` (F g^2, P), from
    :func:`cell_visibility_matrix`, adds the spread rows below the F image rows, each needing
    ``min(ceil(b / g^2), visible in the cell)`` (module docstring); the costs of
    ``weights="visibility"`` still count images, not cells.
    """
    _validate_problem_options(min_points, slack, cooccurrence)
    indptr, indices, shape = _visibility_pattern(visibility)
    cost, weight_name = _point_costs(indices, shape[1], weights)  # counts images, not cells
    n_images, grid = shape[0], 1
    if cells is not None:
        grid = math.isqrt(cells.shape[0] // max(n_images, 1))
        if cells.shape != (grid * grid * n_images, shape[1]):
            raise ValueError("cells must be the cell_visibility_matrix of the same model")
        if cooccurrence and grid > 1:
            raise InputError(
                "the co-occurrence term (Eq. (4)) counts pairs of points per image and cannot "
                "be combined with spread cells: use grid 1 with it",
                field="grid",
            )
    if grid > 1:
        stacked = sp.vstack(
            [
                sp.csr_matrix((np.ones(indices.size, np.int8), indices, indptr), shape=shape),
                sp.csr_matrix(cells),
            ],
            format="csr",
        )
        indptr, indices, shape = _visibility_pattern(stacked)
    required = np.minimum(np.diff(indptr), int(min_points))
    # Cell rows (below the images) need ceil(b / g^2), or all they see.
    required[n_images:] = np.minimum(required[n_images:], -(-int(min_points) // (grid * grid)))
    problem = PointCoverProblem(
        indptr=indptr,
        indices=indices,
        shape=shape,
        min_points=int(min_points),
        required=required,
        cost=cost,
        solver_cost=_tie_broken(cost, weight_name),
        slack=None if slack is None else float(slack),
        cooccurrence=float(cooccurrence),
        weight_name=weight_name,
        grid=grid,
    )
    problem.columns  # noqa: B018 - the per-point lists belong to the instance, not the solve
    return problem


@dataclass
class PointCoverProblem:
    """A covering instance of Park et al. Eq. (2)-(5); build it with :func:`point_cover_problem`."""

    # R rows: the F images, then (grid g > 1) their F g^2 cells.
    indptr: np.ndarray  # (R + 1,) row pointers of A's 0/1 pattern (CSR, int32 or int64)
    indices: np.ndarray  # (nnz,) point of each observation, sorted within each image
    shape: tuple[int, int]  # (R, P)
    min_points: int  # b
    required: np.ndarray  # (R,) int64 r_f = min(b, visible_f); cells min(ceil(b / g^2), visible)
    cost: np.ndarray  # (P,) objective costs as reported
    solver_cost: np.ndarray  # (P,) costs the solvers optimize (tie-broken)
    slack: float | None
    cooccurrence: float
    weight_name: str = "custom"
    grid: int = 1  # > 1: the rows below the images are their g x g cells (module docstring)

    @property
    def n_images(self) -> int:
        """F: the image rows, which come first (the cell rows of a spread problem follow)."""
        return self.shape[0] if self.grid == 1 else self.shape[0] // (1 + self.grid * self.grid)

    @property
    def n_points(self) -> int:
        return self.shape[1]

    @cached_property
    def columns(self) -> tuple[np.ndarray, np.ndarray]:
        """A's pattern by point: (P + 1,) int64 pointers and (nnz,) int64 images, sorted."""
        return _transpose_pattern(self.indptr, self.indices, self.shape[1])

    @cached_property
    def csr(self) -> sp.csr_matrix:
        """A as a (F, P) int8 0/1 scipy matrix (the ILP's linear algebra)."""
        data = np.ones(self.indices.size, dtype=np.int8)
        return sp.csr_matrix((data, self.indices, self.indptr), shape=self.shape)

    @cached_property
    def csc(self) -> sp.csc_matrix:
        pointers, images = self.columns
        data = np.ones(images.size, dtype=np.int8)
        return sp.csc_matrix((data, images, pointers), shape=self.shape)

    @property
    def eps_total(self) -> float:
        """Upper bound on how much the tie-break can add to an optimum: ``sum`` of epsilons."""
        return float(np.sum(self.solver_cost - self.cost))

    def greedy(self, *, should_stop: ShouldStop = None) -> np.ndarray:
        """(P,) bool: the lazy greedy K-cover of Li et al. without its redundant points.

        The solve half of :func:`min_point_cover`'s greedy method (no bound or report), the
        counterpart of ``multiset_multicover``'s ``cover``; ``should_stop`` ends it early.
        """
        return _prune(self, _greedy(self, should_stop=should_stop))

    def coverage(self, selected: np.ndarray) -> np.ndarray:
        """(F,) int64 ``A x``: selected points each image sees."""
        pointers, images = self.columns
        return _column_coverage(
            pointers, images, np.asarray(selected, dtype=np.bool_), self.shape[0]
        )

    def objective(self, selected: np.ndarray, coverage: np.ndarray | None = None) -> float:
        if coverage is None:
            coverage = self.coverage(selected)
        value = float(self.cost[selected].sum())
        if self.slack is not None:
            value += self.slack * float(np.maximum(self.required - coverage, 0).sum())
        if self.cooccurrence:
            value += self.cooccurrence * float((coverage * (coverage - 1) // 2).sum())
        return value

    def integral(self) -> bool:
        """Whether every objective value is an integer (so a bound can be rounded up)."""
        integral_cost = self.weight_name in ("uniform", "visibility") or bool(
            np.all(self.cost == np.round(self.cost))
        )
        integral_slack = self.slack is None or float(self.slack).is_integer()
        return integral_cost and integral_slack and float(self.cooccurrence).is_integer()

    def round_bound(self, bound: float) -> float:
        if not math.isfinite(bound):
            return bound
        if self.integral():
            return float(math.ceil(bound - 1e-6))
        return bound


def _report(progress: Progress, fraction: float, stage: str) -> None:
    if progress is not None:
        progress(fraction, stage)


def _stopped(should_stop: ShouldStop) -> bool:
    return should_stop is not None and bool(should_stop())


# ---------------------------------------------------------------------------------------------
# Kernels on A's pattern (numba; compiled once per install thanks to cache=True)


@numba.njit(cache=True)
def _transpose_pattern(
    indptr: np.ndarray, indices: np.ndarray, n_cols: int
) -> tuple[np.ndarray, np.ndarray]:
    """CSR pattern (rows x cols) -> the pattern by column: (n_cols + 1,) pointers, row indices.

    Rows are scattered in increasing order, so each column's rows come out sorted.
    """
    pointers = np.zeros(n_cols + 1, dtype=np.int64)
    for k in range(indices.size):
        pointers[indices[k] + 1] += 1
    for j in range(n_cols):
        pointers[j + 1] += pointers[j]
    fill = pointers[:-1].copy()
    rows = np.empty(indices.size, dtype=np.int64)
    for r in range(indptr.size - 1):
        for k in range(indptr[r], indptr[r + 1]):
            column = indices[k]
            rows[fill[column]] = r
            fill[column] += 1
    return pointers, rows


@numba.njit(cache=True)
def _column_coverage(
    pointers: np.ndarray, images: np.ndarray, selected: np.ndarray, n_images: int
) -> np.ndarray:
    """(F,) int64 ``A x`` from the pattern by point: each selected point counts in its images."""
    coverage = np.zeros(n_images, dtype=np.int64)
    for i in range(selected.size):
        if selected[i]:
            for k in range(pointers[i], pointers[i + 1]):
                coverage[images[k]] += 1
    return coverage


# ---------------------------------------------------------------------------------------------
# Greedy K-cover (Li et al. 2010) with a lazy max-heap of priority levels

# Between two polls of ``should_stop`` the greedy kernel re-evaluates at least this many points
# (a few milliseconds of work); it pauses between two levels.
_POPS_PER_POLL = 1 << 16
_NO_POLL = np.iinfo(np.int64).max
# What _greedy_run returns besides the queue's sizes.
_FINISHED, _PAUSED, _FULL = 0, 1, 2


@numba.njit(cache=True, inline="always")
def _ahead(key_a: float, point_a: int, key_b: float, point_b: int) -> bool:
    """Heap order: higher priority first, the lower index among equal priorities."""
    return key_a > key_b or (key_a == key_b and point_a < point_b)


@numba.njit(cache=True, inline="always")
def _sift_down(key: np.ndarray, point: np.ndarray, size: int, position: int) -> int:
    """Restore the max-heap below ``position``; returns where its entry ended up."""
    moving_key, moving_point = key[position], point[position]
    while True:
        child = 2 * position + 1
        if child >= size:
            break
        right = child + 1
        if right < size and _ahead(key[right], point[right], key[child], point[child]):
            child = right
        if not _ahead(key[child], point[child], moving_key, moving_point):
            break
        key[position] = key[child]
        point[position] = point[child]
        position = child
    key[position] = moving_key
    point[position] = moving_point
    return position


@numba.njit(cache=True, inline="always")
def _sift_up(key: np.ndarray, point: np.ndarray, position: int) -> None:
    moving_key, moving_point = key[position], point[position]
    while position > 0:
        parent = (position - 1) // 2
        if not _ahead(moving_key, moving_point, key[parent], point[parent]):
            break
        key[position] = key[parent]
        point[position] = point[parent]
        position = parent
    key[position] = moving_key
    point[position] = moving_point


@numba.njit(cache=True)
def _heapify(key: np.ndarray, point: np.ndarray, size: int) -> None:
    # A kernel of its own: arrays a kernel allocates and hands to inlined code in a loop pay
    # reference counting on every iteration; arguments do not.
    for position in range(size // 2 - 1, -1, -1):
        _sift_down(key, point, size, position)


@numba.njit(cache=True, inline="always")
def _level_hash(bits: int) -> int:
    """A hash of a priority from its IEEE bits (all of them: equal hashes only by chance).

    Folds the exponent into the low bits, then a multiplicative mix (splitmix64's finalizer):
    no libm call per lookup, and integer priorities (whose low mantissa bits are all zero)
    still spread over the table.
    """
    bits ^= bits >> 31
    bits *= -7046029254386353131  # 0x9E3779B97F4A7C15 as int64 (wraps, as intended)
    return bits ^ (bits >> 29)


@numba.njit(cache=True)
def _greedy_queue(
    pointers: np.ndarray,
    selected: np.ndarray,
    cost: np.ndarray,
    threshold: float,
    pending_point: np.ndarray,
    pending_value: np.ndarray,
) -> int:
    """Every point not selected that may be worth keeping, with a bound on its priority, into
    ``pending_*``; returns their number.

    The bound is the track length over the cost: a point's gain is at most the images that see
    it and its marginal cost at least ``c_i``. Before any pick it is the priority itself (every
    image a point sees is short, since it sees that point, ``r_f >= 1``, and nothing is
    covered); later it is an upper bound, all the lazy greedy needs. No pass over the
    observations.
    """
    n_pending = 0
    for i in range(pointers.size - 1):
        length = pointers[i + 1] - pointers[i]
        if selected[i] or length == 0:
            continue
        priority = length / cost[i] if cost[i] > 0 else np.inf
        if priority > threshold:
            pending_point[n_pending] = i
            pending_value[n_pending] = priority
            n_pending += 1
    return n_pending


@numba.njit(cache=True)
def _merge_runs(members: np.ndarray, spare: np.ndarray, starts: np.ndarray, count: int) -> bool:
    """Sort ``members[:count]``, a concatenation of ascending runs, by merging runs pairwise.

    A level's list is its points in arrival order, and points arrive in ascending batches (one
    per level processed above it), so there are few runs: O(count log runs), far faster than
    numba's quicksort here. Returns whether the result is in ``spare`` instead of ``members``.
    """
    n_runs = 0
    for k in range(count):
        if k == 0 or members[k] < members[k - 1]:
            starts[n_runs] = k
            n_runs += 1
    starts[n_runs] = count
    source, target = members, spare
    swapped = False
    while n_runs > 1:
        merged = 0
        for r in range(0, n_runs, 2):
            low, middle = starts[r], starts[r + 1]
            high = starts[r + 2] if r + 2 <= n_runs else middle
            i, j, out = low, middle, low
            while i < middle and j < high:
                if source[i] < source[j]:
                    target[out] = source[i]
                    i += 1
                else:
                    target[out] = source[j]
                    j += 1
                out += 1
            while i < middle:
                target[out] = source[i]
                i += 1
                out += 1
            while j < high:
                target[out] = source[j]
                j += 1
                out += 1
            starts[merged] = low
            merged += 1
        starts[merged] = count
        n_runs = merged
        source, target = target, source
        swapped = not swapped
    return swapped


@numba.njit(cache=True)
def _bitmap_sort(members: np.ndarray, bits: np.ndarray, count: int, low: int, high: int) -> None:
    """Sort ``members[:count]`` (distinct, in [low, high]) through the all-zero bitmap ``bits``
    (left all zero): linear in the count and the span's words, for a level that is dense in
    its index range, where merging its runs would copy it several times."""
    for k in range(count):
        point = members[k]
        bits[point >> 6] |= np.int64(1) << (point & 63)
    out = 0
    for w in range(low >> 6, (high >> 6) + 1):
        word = bits[w]
        while word != 0:
            members[out] = (w << 6) + trailing_zeros(word)
            out += 1
            word &= word - 1
        bits[w] = 0


@numba.njit(cache=True)
def _greedy_run(
    pointers: np.ndarray,
    images: np.ndarray,
    selected: np.ndarray,
    deficit: np.ndarray,
    coverage: np.ndarray,
    cost: np.ndarray,
    weight: float,
    threshold: float,
    hard: bool,
    level_value: np.ndarray,
    level_head: np.ndarray,
    level_tail: np.ndarray,
    next_point: np.ndarray,
    heap_value: np.ndarray,
    heap_level: np.ndarray,
    table: np.ndarray,
    members: np.ndarray,
    spare: np.ndarray,
    starts: np.ndarray,
    bits: np.ndarray,
    pending_point: np.ndarray,
    pending_value: np.ndarray,
    n_pending: int,
    n_levels: int,
    n_heap: int,
    max_pops: int,
) -> tuple[int, int, int, int]:
    """Lazy greedy of Li et al. over priority levels, in place.

    Every point waits on the list of the level of its last evaluated priority, an upper bound
    of its true one; a max-heap holds the levels, a hash table (open addressing, linear probing;
    -1 empty, -2 a closed level) finds a level by value. The highest level is taken off the
    heap and its points are re-evaluated in index order: a point still at that priority is the
    best of all (no other bound is higher, and the lower indices at this level are done), so
    it is kept; one that fell goes, once the level is done, to the level of its new priority
    (always lower, so never back to this one); one no longer worth keeping is dropped. Ties
    thus go to the lowest index, exactly as in the sequential greedy. The helpers are written
    out here, not called: numba reference-counts array arguments on every call in a loop.

    Returns (status, pending, levels, heap size). Status: finished (every image has its ``r_f``
    under hard constraints, or nothing is left), paused after ``max_pops`` re-evaluations and
    at least one pick (at a level boundary; the pick guarantees that a run resumed on a new
    queue, whose bounds are loose again, makes progress), or full (``level_value`` needs room
    for the pending points' levels).
    """
    outstanding = 0
    for f in range(deficit.size):
        outstanding += deficit[f]
    mask = table.size - 1
    # The priorities' bit patterns, for the hash (a view; views are renewed with the arrays).
    pending_bits = pending_value.view(np.int64)
    level_bits = level_value.view(np.int64)
    pops = 0
    picks = 0  # a call pauses only after a pick: a resumed run always moves on
    while True:
        if n_levels + n_pending > level_value.size:
            return _FULL, n_pending, n_levels, n_heap
        for k in range(n_pending):
            point, value = pending_point[k], pending_value[k]
            slot = _level_hash(pending_bits[k]) & mask
            free = -1
            level = -1
            while table[slot] != -1:
                entry = table[slot]
                if entry >= 0 and level_value[entry] == value:
                    level = entry
                    break
                if entry == -2 and free < 0:
                    free = slot
                slot = (slot + 1) & mask
            if level < 0:
                level = n_levels
                n_levels += 1
                table[slot if free < 0 else free] = level
                level_value[level] = value
                level_head[level] = -1
                heap_value[n_heap] = value
                heap_level[n_heap] = level
                _sift_up(heap_value, heap_level, n_heap)
                n_heap += 1
            next_point[point] = -1  # appended: a list keeps its points in arrival order
            if level_head[level] < 0:
                level_head[level] = point
            else:
                next_point[level_tail[level]] = point
            level_tail[level] = point
        n_pending = 0
        if n_heap == 0 or (hard and outstanding == 0):
            return _FINISHED, n_pending, n_levels, n_heap
        if pops >= max_pops and picks > 0:
            return _PAUSED, n_pending, n_levels, n_heap
        level = heap_level[0]
        value = level_value[level]
        n_heap -= 1
        heap_value[0] = heap_value[n_heap]
        heap_level[0] = heap_level[n_heap]
        _sift_down(heap_value, heap_level, n_heap, 0)
        slot = _level_hash(level_bits[level]) & mask
        while table[slot] != level:
            slot = (slot + 1) & mask
        table[slot] = -2
        count = 0
        low, high = next_point.size, -1
        point = level_head[level]
        while point >= 0:
            members[count] = point
            count += 1
            low = min(low, point)
            high = max(high, point)
            point = next_point[point]
        if (high >> 6) - (low >> 6) < 2 * count:
            ordered = members  # dense: sorted by a bitmap of the level's points (no merging)
            _bitmap_sort(members, bits, count, low, high)
        else:
            ordered = spare if _merge_runs(members, spare, starts, count) else members
        for k in range(count):
            if hard and outstanding == 0:
                break
            top = ordered[k]
            pops += 1
            # Its priority, gain per marginal cost: the images still short of ``r_f`` that see
            # it over ``c_i + W sum_f c_f`` (Eq. (3) weights; Eq. (4): the co-occurrences it
            # would add). Written out: an inlined helper taking the arrays pays reference
            # counting on every re-evaluation (measured: half the run on sacre_coeur).
            gain = 0
            marginal = cost[top]
            if weight == 0:
                for j in range(pointers[top], pointers[top + 1]):
                    if deficit[images[j]] > 0:
                        gain += 1
            else:
                covered = 0
                for j in range(pointers[top], pointers[top + 1]):
                    image = images[j]
                    if deficit[image] > 0:
                        gain += 1
                    covered += coverage[image]
                marginal += weight * covered
            if gain == 0:
                priority = 0.0
            elif marginal > 0:
                priority = gain / marginal
            else:
                priority = np.inf
            if priority >= value:
                selected[top] = True
                picks += 1
                for j in range(pointers[top], pointers[top + 1]):
                    image = images[j]
                    coverage[image] += 1
                    if deficit[image] > 0:
                        deficit[image] -= 1
                        outstanding -= 1
            elif priority > threshold:
                pending_point[n_pending] = top
                pending_value[n_pending] = priority
                n_pending += 1


@numba.njit(cache=True)
def _level_table(
    level_value: np.ndarray, heap_level: np.ndarray, n_heap: int, size: int
) -> np.ndarray:
    """A fresh hash table of the open levels (those still on the heap), ``size`` a power of 2."""
    table = np.full(size, -1, dtype=np.int64)
    mask = size - 1
    level_bits = level_value.view(np.int64)
    for k in range(n_heap):
        level = heap_level[k]
        slot = _level_hash(level_bits[level]) & mask
        while table[slot] >= 0:
            slot = (slot + 1) & mask
        table[slot] = level
    return table


@numba.njit(cache=True, inline="always")
def _table_size(n_levels: int) -> int:
    """Power of two at least twice the level capacity: probes stay short."""
    size = 16
    while size < 2 * n_levels:
        size *= 2
    return size


@numba.njit(cache=True)
def _grown(values: np.ndarray, size: int) -> np.ndarray:
    out = np.empty(size, dtype=values.dtype)
    out[: values.size] = values
    return out


@numba.njit(cache=True)
def _greedy_solve(
    pointers: np.ndarray,
    images: np.ndarray,
    selected: np.ndarray,
    deficit: np.ndarray,
    coverage: np.ndarray,
    cost: np.ndarray,
    weight: float,
    threshold: float,
    hard: bool,
    max_pops: int,
) -> bool:
    """The lazy greedy from the state (``selected``, ``deficit``, ``coverage``, updated in place)
    in one compiled call: its work arrays, the queue of every point, :func:`_greedy_run`, and
    more level room whenever it asks. Returns whether it finished; False: it paused after
    ``max_pops`` re-evaluations, and calling it again on the state continues the same run,
    since every pick is the best true priority (lowest index among ties) of the state it is
    made from, whatever upper bounds the queue held.
    """
    n_points = pointers.size - 1
    next_point = np.empty(n_points, dtype=np.int64)
    members = np.empty(n_points, dtype=np.int64)
    spare = np.empty(n_points, dtype=np.int64)
    bits = np.zeros(n_points // 64 + 1, dtype=np.int64)
    starts = np.empty(n_points + 1, dtype=np.int64)
    pending_point = np.empty(n_points, dtype=np.int64)
    pending_value = np.empty(n_points, dtype=np.float64)
    n_pending = _greedy_queue(pointers, selected, cost, threshold, pending_point, pending_value)
    capacity = n_pending + 16  # the first levels: at most one per point; more on demand
    level_value = np.empty(capacity, dtype=np.float64)
    level_head = np.empty(capacity, dtype=np.int64)
    level_tail = np.empty(capacity, dtype=np.int64)
    heap_value = np.empty(capacity, dtype=np.float64)
    heap_level = np.empty(capacity, dtype=np.int64)
    table = np.full(_table_size(capacity), -1, dtype=np.int64)
    n_levels = n_heap = 0
    while True:
        status, n_pending, n_levels, n_heap = _greedy_run(
            pointers, images, selected, deficit, coverage, cost, weight, threshold, hard,
            level_value, level_head, level_tail, next_point, heap_value, heap_level, table,
            members, spare, starts, bits, pending_point, pending_value, n_pending, n_levels,
            n_heap, max_pops,
        )  # fmt: skip
        if status != _FULL:
            return status == _FINISHED
        capacity = 2 * capacity + n_points  # room for one more level per point, a fresh table
        level_value = _grown(level_value, capacity)
        level_head = _grown(level_head, capacity)
        level_tail = _grown(level_tail, capacity)
        heap_value = _grown(heap_value, capacity)
        heap_level = _grown(heap_level, capacity)
        table = _level_table(level_value, heap_level, n_heap, _table_size(capacity))


def _pops_per_poll(problem: PointCoverProblem) -> int:
    """Re-evaluations between two polls of ``should_stop``: at least ``_POPS_PER_POLL`` (a few
    milliseconds), and at least one per observation, so that resuming (a new queue: every point
    back at its track-length bound, so at most one more re-evaluation each, one pass over the
    observations) at most doubles the work."""
    return max(_POPS_PER_POLL, int(problem.indices.size))


def _greedy(
    problem: PointCoverProblem,
    *,
    start: np.ndarray | None = None,
    should_stop: ShouldStop = None,
) -> np.ndarray:
    """Lazy greedy multicover (Li et al.): repeatedly keep the point with the best gain per cost.

    The gain of point i is the number of images that see it and are still short of
    ``r_f = min(b, visible_f)``; its cost is ``c_i`` (Eq. (2)/(3)) plus, under Eq. (4),
    ``W * sum_f c_f`` over its images (the co-occurrences it would add). Gains only fall and costs
    only rise as points are kept, so a stale priority is an upper bound (Li et al.'s lazy
    evaluation): points wait on the level of their last priority, a max-heap of levels gives
    the highest, and only its points are re-evaluated (numba kernels, one compiled call without
    ``should_stop``; with it, one per poll). Ties go to the lowest point index, so the result is
    exactly the sequential greedy's. With slack (Eq. (5)) a point is kept only while
    ``lambda * gain > cost``. Returns a (P,) bool selection; ``start`` is kept from the outset.
    """
    if start is None:
        selected = np.zeros(problem.n_points, dtype=np.bool_)
    else:
        selected = np.array(start, dtype=np.bool_)
    lam = problem.slack
    if lam is not None and lam <= 0:
        return selected
    threshold = 0.0 if lam is None else 1.0 / lam  # keep a point only when gain/cost > this
    pointers, images = problem.columns
    if start is None:
        coverage = np.zeros(problem.shape[0], dtype=np.int64)
        deficit = problem.required.astype(np.int64)
    else:
        coverage = problem.coverage(selected)
        deficit = np.maximum(problem.required - coverage, 0)
    max_pops = _NO_POLL if should_stop is None else _pops_per_poll(problem)
    while not _greedy_solve(
        pointers, images, selected, deficit, coverage, problem.solver_cost,
        float(problem.cooccurrence), threshold, lam is None, max_pops,
    ):  # fmt: skip
        if _stopped(should_stop):
            break
    return selected


@numba.njit(cache=True)
def _prune_run(
    pointers: np.ndarray,
    images: np.ndarray,
    selected: np.ndarray,
    required: np.ndarray,
    cost: np.ndarray,
    removal_key: np.ndarray,
) -> None:
    """Drop each selected point whose every image keeps ``r_f`` without it (in place), trying
    them in increasing ``removal_key`` (empty: fewest images first, then highest ``cost``)."""
    cols = np.nonzero(selected)[0]
    key = np.empty(cols.size, dtype=np.float64)
    if removal_key.size:
        for j in range(cols.size):
            key[j] = removal_key[cols[j]]
    else:
        scale = (cost.max() if cost.size else 0.0) + 1.0
        for j in range(cols.size):
            i = cols[j]
            key[j] = (pointers[i + 1] - pointers[i]) - cost[i] / scale
    order = cols[np.argsort(key, kind="mergesort")]  # stable: ties in index order
    coverage = _column_coverage(pointers, images, selected, required.size)
    for i in order:
        redundant = True
        for k in range(pointers[i], pointers[i + 1]):
            if coverage[images[k]] <= required[images[k]]:
                redundant = False
                break
        if redundant:
            selected[i] = False
            for k in range(pointers[i], pointers[i + 1]):
                coverage[images[k]] -= 1


def _prune(
    problem: PointCoverProblem, selected: np.ndarray, *, removal_key: np.ndarray | None = None
) -> np.ndarray:
    """Drop redundant points: those whose every image keeps ``r_f`` points without them.

    Removing such a point never raises the slack (Eq. (5)) and lowers the cost and the
    co-occurrence penalty (Eq. (4)). Candidates are tried once each, in increasing
    ``removal_key`` (default: fewest images first, then highest cost); coverage only falls
    during the pass, so a point kept stays needed and the result has no redundant point.
    """
    selected = np.array(selected, dtype=np.bool_)
    pointers, images = problem.columns
    key = _NO_KEY if removal_key is None else np.asarray(removal_key, dtype=np.float64)
    _prune_run(pointers, images, selected, problem.required, problem.solver_cost, key)
    return selected


_NO_KEY = np.zeros(0, dtype=np.float64)


@numba.njit(cache=True)
def _knapsack_bound(lengths: np.ndarray, cost: np.ndarray, need: float, slack: float) -> float:
    """Fractional knapsack: least cost of ``need`` coverage units from items (length, cost).

    ``slack`` < 0: none; else ``need`` extra units at ``slack`` each (Eq. (5)'s slack variables).
    Zero-cost items are taken first, then by decreasing length per cost, from a max-heap: only
    the items taken get ordered.
    """
    n = lengths.size
    ratio = np.empty(n + 1, dtype=np.float64)
    item = np.empty(n + 1, dtype=np.int64)
    item_length = np.empty(n + 1, dtype=np.float64)
    item_cost = np.empty(n + 1, dtype=np.float64)
    size = 0
    for i in range(n + 1):
        if i < n:
            length, value = float(lengths[i]), cost[i]
        elif slack >= 0:
            length, value = need, slack * need
        else:
            break
        if length <= 0:
            continue
        if value <= 0:
            need -= length
            continue
        ratio[size] = length / value
        item[size] = size
        item_length[size] = length
        item_cost[size] = value
        size += 1
    if need <= 0:
        return 0.0
    _heapify(ratio, item, size)
    spent = 0.0
    while size > 0:
        top = item[0]
        if item_length[top] >= need:
            return spent + item_cost[top] * need / item_length[top]
        spent += item_cost[top]
        need -= item_length[top]
        size -= 1
        ratio[0] = ratio[size]
        item[0] = item[size]
        _sift_down(ratio, item, size, 0)
    return spent


def _aggregate_bound(problem: PointCoverProblem) -> float:
    """A cheap proven bound: the LP of the single aggregated constraint sum_f (A x)_f >= sum r_f.

    Fractional knapsack: points by images-per-cost, slack units (cost lambda, one unit each) when
    allowed; the co-occurrence term is >= 0 and ignored. Valid for every variant.
    """
    need = float(problem.required.sum())
    if need <= 0:
        return 0.0
    pointers, _ = problem.columns
    slack = -1.0 if problem.slack is None else float(problem.slack)
    return _knapsack_bound(np.diff(pointers), problem.cost, need, slack)


# ---------------------------------------------------------------------------------------------
# ILP: reductions, LP bound, LP-guided primal, warm-started MIP


@dataclass
class _Reduced:
    """The reduced covering problem over merged columns ("groups") of the free points."""

    matrix: sp.csr_matrix  # (R, G) rows x groups, 0/1
    row_need: np.ndarray  # (R,) residual requirement
    row_base: np.ndarray  # (R,) coverage already given by fixed points (for Eq. (4))
    group_cost: np.ndarray  # (G,) solver cost per unit
    group_upper: np.ndarray  # (G,) number of points in the group
    members: list[np.ndarray] | None  # filled lazily
    member_order: np.ndarray  # (P_free,) original columns sorted by group
    member_bounds: np.ndarray  # (G + 1,) slices of member_order per group
    fixed: np.ndarray  # (P,) bool points fixed to 1
    constant: float  # solver cost of the fixed points


def _solve_ilp(
    problem: PointCoverProblem,
    *,
    time_limit: float | None,
    mip_gap: float,
    should_stop: ShouldStop,
    progress: Progress,
    max_cooccurrence_terms: int,
    started: float,
) -> tuple[np.ndarray, float, str, float | None, dict]:
    def remaining() -> float | None:
        if time_limit is None:
            return None
        return max(time_limit - (time.perf_counter() - started), 0.0)

    _report(progress, 0.05, "reduce")
    reduced = _reduce(problem)
    stats = {
        "fixed_points": int(reduced.fixed.sum()),
        "free_points": int(reduced.member_order.size),
        "groups": int(reduced.group_upper.size),
        "rows": int(reduced.matrix.shape[0]),
    }
    if problem.cooccurrence:
        terms = int(_cooccurrence_units(reduced).sum())
        stats["cooccurrence_terms"] = terms
        if terms > max_cooccurrence_terms:
            raise InputError(
                f"the co-occurrence model (Eq. (4)) needs {terms:,} auxiliary variables, more "
                f"than the limit of {max_cooccurrence_terms:,}; use --method greedy, a smaller "
                "model (--keep-images) or no --cooccurrence",
                field="cooccurrence",
            )
    # A starting primal: greedy plus pruning on the whole problem (always feasible).
    _report(progress, 0.1, "greedy")
    best = _prune(problem, _greedy(problem, start=reduced.fixed))
    best_value = _solver_objective(problem, best)
    if reduced.group_upper.size == 0:
        value = _solver_objective(problem, reduced.fixed) - problem.eps_total
        return reduced.fixed, value, STATUS_OPTIMAL, value, stats

    _report(progress, 0.2, "lp")
    model = _build_model(problem, reduced)
    n_groups = reduced.group_upper.size
    if problem.cooccurrence:
        lp = solve_milp(
            model.cost, model.matrix, model.row_lower, model.row_upper,
            col_lower=model.col_lower, col_upper=model.col_upper, integer=False,
            time_limit=remaining(), solver="ipm", should_stop=should_stop,
        )  # fmt: skip
        lp_x = lp.x
        lp_value = lp.lower_bound
        if math.isfinite(lp_value):
            # Interior point without crossover: allow for its tolerance.
            lp_value -= 1e-7 * max(1.0, abs(lp_value))
        stats["lp_status"] = lp.status
    else:
        start_groups = np.flatnonzero(_groups_from_selection(reduced, best) > 0)
        lp_limit = (
            None
            if time_limit is None
            else time.perf_counter() + _LP_TIME_SHARE * (remaining() or 0.0)
        )

        def lp_remaining() -> float | None:
            return None if lp_limit is None else max(lp_limit - time.perf_counter(), 0.0)

        lp_x, lp_value, cg_stats = _lp_by_column_generation(
            model, n_groups, start_groups, remaining=lp_remaining, should_stop=should_stop
        )
        stats.update(cg_stats)
    lp_bound: float | None = None
    bound = -math.inf
    if math.isfinite(lp_value):
        lp_bound = reduced.constant + lp_value
        bound = lp_bound
    stats["lp_seconds"] = round(time.perf_counter() - started, 3)

    if lp_x is not None and not _stopped(should_stop):
        _report(progress, 0.35, "lp rounding")
        member_value = _member_values(reduced, lp_x[:n_groups], problem)
        rounding_started = time.perf_counter()
        for position, threshold in enumerate((0.5, 0.3, 0.7, 0.9)):
            # Each rounding costs about as much as the first: none that would end past the limit.
            left = remaining()
            spent = (time.perf_counter() - rounding_started) / max(position, 1)
            if position and left is not None and left < 1.5 * spent:
                break
            start = reduced.fixed | (member_value >= threshold)
            candidate = _prune(problem, _greedy(problem, start=start), removal_key=member_value)
            value = _solver_objective(problem, candidate)
            if value < best_value:
                best, best_value = candidate, value
        stats["rounding_objective"] = round(best_value, 6)

    full_mip = n_groups <= _FULL_MIP_MAX_GROUPS
    if (
        lp_x is not None
        and n_groups > _SMALL_PROBLEM_COLUMNS
        and not _stopped(should_stop)
        and (remaining() is None or remaining() > 1.0)
    ):
        # Sub-MIP over the LP's fractional groups (the others fixed at their LP value): a large
        # neighbourhood of the LP optimum that HiGHS searches far faster than the full MIP.
        _report(progress, 0.5, "lp-fixing sub-MIP")
        x_lp = lp_x[:n_groups]
        upper = reduced.group_upper.astype(np.float64)
        col_lower = model.col_lower.copy()
        col_upper = model.col_upper.copy()
        col_lower[:n_groups] = np.where(x_lp >= upper - 1e-3, upper, 0.0)
        col_upper[:n_groups] = np.where(x_lp <= 1e-3, 0.0, upper)
        stats["submip_free_groups"] = int(np.count_nonzero(col_lower < col_upper))
        left = remaining()
        budget = None if left is None else (0.5 if full_mip else 1.0) * left
        active = np.flatnonzero(col_upper > 0)
        warm = np.zeros(model.cost.size)
        warm[:n_groups] = np.clip(_groups_from_selection(reduced, best), col_lower[:n_groups],
                                  col_upper[:n_groups])  # fmt: skip
        warm = _complete_warm_start(problem, reduced, model, warm)
        sub = solve_milp(
            model.cost[active], model.matrix[:, active], model.row_lower, model.row_upper,
            col_lower=col_lower[active], col_upper=col_upper[active],
            integer=model.integer[active], time_limit=budget, mip_gap=mip_gap,
            warm_start=warm[active], should_stop=should_stop,
        )  # fmt: skip
        if sub.x is not None:
            x_sub = np.zeros(model.cost.size)
            x_sub[active] = sub.x
            candidate = _selection_from_groups(reduced, x_sub[:n_groups], problem)
            candidate = _prune(problem, _greedy(problem, start=candidate))
            value = _solver_objective(problem, candidate)
            if value < best_value:
                best, best_value = candidate, value
        stats["submip_seconds"] = round(sub.runtime_s, 3)
        stats["submip_status"] = sub.status

    status = STATUS_TIME_LIMIT
    if full_mip and not _stopped(should_stop) and (remaining() is None or remaining() > 0.5):
        _report(progress, 0.7, "mip")
        mip_bound, mip_x, mip_optimal = _solve_components(
            problem, reduced, model, best, mip_gap=mip_gap, remaining=remaining,
            should_stop=should_stop,
        )  # fmt: skip
        if mip_x is not None:
            candidate = _selection_from_groups(reduced, mip_x, problem)
            if _feasible(problem, candidate):
                candidate = _prune(problem, candidate)
                value = _solver_objective(problem, candidate)
                if value < best_value:
                    best, best_value = candidate, value
        if math.isfinite(mip_bound):
            bound = max(bound, reduced.constant + mip_bound)
        status = STATUS_OPTIMAL if mip_optimal else STATUS_TIME_LIMIT
    elif _stopped(should_stop):
        status = STATUS_STOPPED
    elif not full_mip:
        status = STATUS_MIP_SKIPPED
    # Bounds above refer to the tie-broken costs: subtract what the tie-break can add.
    bound = bound - problem.eps_total if math.isfinite(bound) else bound
    bound = max(bound, _aggregate_bound(problem))  # when the LP got no time at all
    if lp_bound is not None:
        lp_bound -= problem.eps_total
    return best, bound, status, lp_bound, stats


def _lp_by_column_generation(
    model: _Model,
    n_groups: int,
    start_groups: np.ndarray,
    *,
    remaining: Callable[[], float | None],
    should_stop: ShouldStop,
    max_rounds: int = 40,
) -> tuple[np.ndarray | None, float, dict]:
    """LP relaxation of the covering ILP by column generation, with a certified bound.

    Restricted LPs (interior point) over a growing set of groups -- starting from a feasible
    primal's, plus every slack column -- are priced with their row duals ``y``: groups with a
    negative reduced cost ``d = c - A^T y`` join. Any ``y >= 0`` gives the Lagrangian bound
    ``need . y - sum_j u_j max(0, -d_j)`` for ``min c x, A x >= need, 0 <= x <= u``; it is
    computed here from the duals, so the bound does not rest on solver tolerances, and equals
    the LP optimum once no column prices out. Returns (LP solution over all model columns,
    best bound, stats).
    """
    n_cols = model.cost.size
    cost, upper, need = model.cost, model.col_upper, model.row_lower
    matrix_t = sp.csr_matrix(model.matrix.T)
    in_set = np.zeros(n_cols, dtype=bool)
    in_set[start_groups] = True
    in_set[n_groups:] = True
    best_bound = -math.inf
    x_full: np.ndarray | None = None
    rounds = 0
    for rounds in range(1, max_rounds + 1):  # noqa: B007 - reported below
        cols = np.flatnonzero(in_set)
        left = remaining()
        if (left is not None and left <= 0.05) or _stopped(should_stop):
            break
        sol = solve_milp(
            cost[cols], model.matrix[:, cols], need, model.row_upper,
            col_lower=model.col_lower[cols], col_upper=upper[cols], integer=False,
            time_limit=left, solver="ipm", should_stop=should_stop,
            highs_options=_CG_IPM_OPTIONS,
        )  # fmt: skip
        if sol.x is None or sol.row_dual is None:
            break
        x_full = np.zeros(n_cols)
        x_full[cols] = sol.x
        y = np.clip(sol.row_dual, 0.0, None)
        reduced_cost = cost - matrix_t @ y
        bound = float(need @ y - upper @ np.maximum(-reduced_cost, 0.0))
        best_bound = max(best_bound, bound)
        if sol.objective - bound > 1e-6 * max(1.0, abs(sol.objective)):
            # Duals of a restricted LP: a few subgradient steps on the full Lagrangian dual
            # (Polyak steps towards the restricted optimum, an upper bound) tighten the bound.
            best_bound = max(
                best_bound,
                _subgradient_bound(model.matrix, matrix_t, cost, upper, need, y, sol.objective),
            )
        entering = np.flatnonzero(~in_set & (reduced_cost < -1e-9))
        if entering.size == 0 or sol.objective - best_bound <= 1e-9 * max(1.0, sol.objective):
            break
        most = max(5_000, cols.size // 2)
        if entering.size > most:
            entering = entering[np.argpartition(reduced_cost[entering], most)[:most]]
        in_set[entering] = True
    stats = {"lp_rounds": rounds, "lp_columns": int(in_set[:n_groups].sum())}
    return x_full, best_bound, stats


def _subgradient_bound(
    matrix: sp.csr_matrix,
    matrix_t: sp.csr_matrix,
    cost: np.ndarray,
    upper: np.ndarray,
    need: np.ndarray,
    y: np.ndarray,
    target: float,
    steps: int = 25,
) -> float:
    """Best Lagrangian bound ``need.y - sum_j u_j max(0, (A'y)_j - c_j)`` met by subgradient ascent.

    Valid for every ``y >= 0`` (weak duality), whatever the steps; ``target`` (an upper bound on
    the dual optimum) sets Polyak step lengths.
    """
    best = -math.inf
    scale = 1.0
    for _ in range(steps):
        reduced_cost = cost - matrix_t @ y
        negative = reduced_cost < 0
        value = float(need @ y + upper[negative] @ reduced_cost[negative])
        if value > best:
            best = value
        else:
            scale *= 0.5
        gradient = need - matrix @ (upper * negative)
        norm = float(gradient @ gradient)
        if norm <= 0 or target - best <= 1e-9 * max(1.0, abs(target)):
            break
        y = np.maximum(y + scale * (target - value) / norm * gradient, 0.0)
    return best


def _solver_objective(problem: PointCoverProblem, selected: np.ndarray) -> float:
    coverage = problem.coverage(selected)
    value = float(problem.solver_cost[selected].sum())
    if problem.slack is not None:
        value += problem.slack * float(np.maximum(problem.required - coverage, 0).sum())
    elif np.any(coverage < problem.required):
        return math.inf
    if problem.cooccurrence:
        value += problem.cooccurrence * float((coverage * (coverage - 1) // 2).sum())
    return value


def _feasible(problem: PointCoverProblem, selected: np.ndarray) -> bool:
    return problem.slack is not None or bool(np.all(problem.coverage(selected) >= problem.required))


def _reduce(problem: PointCoverProblem) -> _Reduced:
    """Exact reductions of the covering ILP (Eq. (2)-(5)) before HiGHS sees it.

    1. Hard constraints only: an image whose residual need equals the number of free points it
       sees (a capped image, or one made tight by earlier fixings) forces all of them; repeated
       to a fixpoint.
    2. Images already satisfied are dropped (kept for Eq. (4), whose penalty they still carry);
       points that then see no remaining image are dropped (they can only add cost).
    3. Points with identical visibility (over the remaining images) and identical cost become
       one integer variable bounded by their number (checked exactly, not only by hash).
    4. Identical image rows keep only the largest need (hard constraints, no Eq. (4)).
    """
    csr, csc = problem.csr, problem.csc
    n_images, n_points = csr.shape
    hard = problem.slack is None
    fixed = np.zeros(n_points, dtype=bool)
    if hard:
        while True:
            free_count = np.asarray(csr @ (~fixed).astype(np.int64)).ravel()
            need = problem.required - np.asarray(csr @ fixed.astype(np.int64)).ravel()
            tight = (need > 0) & (need >= free_count)
            if not tight.any():
                break
            newly = np.zeros(n_points, dtype=bool)
            newly[csr[np.flatnonzero(tight)].indices] = True
            newly &= ~fixed
            if not newly.any():
                break
            fixed |= newly
    base = np.asarray(csr @ fixed.astype(np.int64)).ravel()
    need = np.maximum(problem.required - base, 0)
    keep_rows = need > 0
    if problem.cooccurrence:
        keep_rows = np.asarray(csr @ (~fixed).astype(np.int64)).ravel() > 0
    free = np.flatnonzero(~fixed)
    sub = csc[:, free][keep_rows]  # rows kept x free columns
    sub = sp.csc_matrix(sub)
    sub.sort_indices()
    lengths = np.diff(sub.indptr)
    useful = lengths > 0
    free, sub = free[useful], sub[:, np.flatnonzero(useful)]
    sub = sp.csc_matrix(sub)
    sub.sort_indices()
    group_of = _identical_columns(sub, problem.solver_cost[free])
    n_groups = int(group_of.max()) + 1 if group_of.size else 0
    member_order = np.argsort(group_of, kind="stable")
    member_bounds = np.searchsorted(group_of[member_order], np.arange(n_groups + 1))
    representative = free[member_order[member_bounds[:-1]]] if n_groups else free[:0]
    rep_local = member_order[member_bounds[:-1]] if n_groups else np.zeros(0, np.int64)
    matrix = sp.csr_matrix(sub[:, rep_local]) if n_groups else sp.csr_matrix((sub.shape[0], 0))
    row_need = need[keep_rows]
    row_base = base[keep_rows]
    if hard and not problem.cooccurrence and matrix.shape[0]:
        matrix, row_need, row_base = _dedup_rows(matrix, row_need, row_base)
    constant = float(problem.solver_cost[fixed].sum())
    if problem.cooccurrence:
        # Coverage by fixed points is a constant part of the Eq. (4) penalty.
        constant += problem.cooccurrence * float((base * (base - 1) // 2).sum())
    return _Reduced(
        matrix=matrix,
        row_need=row_need,
        row_base=row_base,
        group_cost=problem.solver_cost[representative],
        group_upper=np.diff(member_bounds).astype(np.int64),
        members=None,
        member_order=free[member_order],
        member_bounds=member_bounds,
        fixed=fixed,
        constant=constant,
    )


def _column_hashes(csc: sp.csc_matrix, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    keys = rng.integers(1, np.iinfo(np.int64).max, csc.shape[0], dtype=np.int64).astype(np.uint64)
    values = keys[csc.indices]
    lengths = np.diff(csc.indptr)
    out = np.zeros(csc.shape[1], dtype=np.uint64)
    nonempty = lengths > 0
    if values.size:
        sums = np.add.reduceat(values, csc.indptr[:-1][nonempty])
        out[nonempty] = sums
    return out


def _identical_columns(csc: sp.csc_matrix, cost: np.ndarray) -> np.ndarray:
    """Group id per column: equal ids exactly when the columns (row sets) and costs are equal."""
    n = csc.shape[1]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    lengths = np.diff(csc.indptr)
    h1, h2 = _column_hashes(csc, 1), _column_hashes(csc, 2)
    order = np.lexsort((h2, h1, lengths, cost))
    new_group = np.zeros(n, dtype=bool)
    new_group[0] = True
    for key in (cost[order], lengths[order], h1[order], h2[order]):
        new_group[1:] |= key[1:] != key[:-1]
    group_sorted = np.cumsum(new_group) - 1
    group_of = np.empty(n, dtype=np.int64)
    group_of[order] = group_sorted
    # Verify against each group's first column; a (never yet seen) hash collision splits off.
    first_col = order[np.flatnonzero(new_group)]
    rep = first_col[group_of]
    entries = np.arange(csc.nnz)
    owner = np.repeat(np.arange(n), lengths)
    rank = entries - csc.indptr[owner]
    mismatch = csc.indices != csc.indices[csc.indptr[rep[owner]] + rank]
    bad = np.unique(owner[mismatch])
    if bad.size:
        group_of[bad] = group_of.max() + 1 + np.arange(bad.size)
        _, group_of = np.unique(group_of, return_inverse=True)
    return group_of


def _dedup_rows(
    matrix: sp.csr_matrix, need: np.ndarray, base: np.ndarray
) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
    """Identical rows: keep one, with the largest need (the others are implied)."""
    csc_view = sp.csc_matrix(matrix.T)  # columns of the transpose are the rows
    csc_view.sort_indices()
    group = _identical_columns(csc_view, np.zeros(matrix.shape[0]))
    n_groups = int(group.max()) + 1
    order = np.lexsort((-need, group))
    starts = np.searchsorted(group[order], np.arange(n_groups))
    first = order[starts]
    keep = np.sort(first)
    return matrix[keep], need[keep], base[keep]


def _cooccurrence_units(reduced: _Reduced) -> np.ndarray:
    """(R,) the most coverage each row can gain from free points: its Eq. (4) unit count."""
    return np.asarray(reduced.matrix @ reduced.group_upper).ravel().astype(np.int64)


@dataclass
class _Model:
    cost: np.ndarray
    matrix: sp.csr_matrix
    row_lower: np.ndarray
    row_upper: np.ndarray
    col_lower: np.ndarray
    col_upper: np.ndarray
    integer: np.ndarray
    n_slack: int
    n_units: int


def _build_model(problem: PointCoverProblem, reduced: _Reduced) -> _Model:
    """HiGHS model over [groups | slacks (Eq. (5)) | co-occurrence units (Eq. (4))].

    Covering rows: ``A x + xi >= need``. Eq. (4) rows: ``A x - sum_k u_k <= 0`` with
    ``u_k in [0, 1]`` costing ``W (base + k - 1)`` for the k-th extra point seen by the image:
    convex, so any optimum fills the units in order and their cost is exactly
    ``W (C(base + c, 2) - C(base, 2))``.
    """
    n_rows, n_groups = reduced.matrix.shape
    inf = math.inf
    blocks = [reduced.matrix.astype(np.float64)]
    costs = [reduced.group_cost.astype(np.float64)]
    col_lower = [np.zeros(n_groups)]
    col_upper = [reduced.group_upper.astype(np.float64)]
    integer = [np.ones(n_groups, dtype=bool)]
    cover_rows = reduced.row_need > 0
    n_slack = 0
    if problem.slack is not None:
        slack_rows = np.flatnonzero(cover_rows)
        n_slack = slack_rows.size
        blocks.append(
            sp.csr_matrix(
                (np.ones(n_slack), (slack_rows, np.arange(n_slack))), shape=(n_rows, n_slack)
            )
        )
        costs.append(np.full(n_slack, float(problem.slack)))
        col_lower.append(np.zeros(n_slack))
        col_upper.append(reduced.row_need[slack_rows].astype(np.float64))
        integer.append(np.ones(n_slack, dtype=bool))
    top = sp.hstack(blocks, format="csr")
    row_lower = np.where(cover_rows, reduced.row_need, -inf).astype(np.float64)
    row_upper = np.full(n_rows, inf)
    matrix = top
    n_units = 0
    if problem.cooccurrence:
        units = _cooccurrence_units(reduced)
        n_units = int(units.sum())
        unit_row = np.repeat(np.arange(n_rows), units)
        k = np.arange(n_units) - np.repeat(np.cumsum(units) - units, units)  # 0-based
        unit_cost = problem.cooccurrence * (reduced.row_base[unit_row] + k)
        n_top = top.shape[1]
        coverage_rows = sp.hstack(
            [reduced.matrix.astype(np.float64), sp.csr_matrix((n_rows, n_top - n_groups)),
             sp.csr_matrix((-np.ones(n_units), (unit_row, np.arange(n_units))),
                           shape=(n_rows, n_units))],
            format="csr",
        )  # fmt: skip
        top = sp.hstack([top, sp.csr_matrix((n_rows, n_units))], format="csr")
        matrix = sp.vstack([top, coverage_rows], format="csr")
        row_lower = np.concatenate([row_lower, np.full(n_rows, -inf)])
        row_upper = np.concatenate([row_upper, np.zeros(n_rows)])
        costs.append(unit_cost)
        col_lower.append(np.zeros(n_units))
        col_upper.append(np.ones(n_units))
        integer.append(np.zeros(n_units, dtype=bool))
    # Rows with nothing to enforce (Eq. (4) rows keep their coverage definition only).
    return _Model(
        cost=np.concatenate(costs),
        matrix=matrix,
        row_lower=row_lower,
        row_upper=row_upper,
        col_lower=np.concatenate(col_lower),
        col_upper=np.concatenate(col_upper),
        integer=np.concatenate(integer),
        n_slack=n_slack,
        n_units=n_units,
    )


def _member_values(
    reduced: _Reduced, x_groups: np.ndarray, problem: PointCoverProblem
) -> np.ndarray:
    """Spread each group's LP value over its points in order: (P,) values in [0, 1]."""
    n_points = problem.n_points
    values = np.zeros(n_points)
    values[reduced.fixed] = 1.0
    sizes = np.diff(reduced.member_bounds)
    rank = np.arange(reduced.member_order.size) - np.repeat(reduced.member_bounds[:-1], sizes)
    group_value = np.repeat(np.clip(x_groups, 0, None), sizes)
    values[reduced.member_order] = np.clip(group_value - rank, 0.0, 1.0)
    return values


def _selection_from_groups(
    reduced: _Reduced, x_groups: np.ndarray, problem: PointCoverProblem
) -> np.ndarray:
    counts = np.rint(np.clip(x_groups, 0, reduced.group_upper)).astype(np.int64)
    return reduced.fixed | (_member_values(reduced, counts.astype(np.float64), problem) >= 0.5)


def _groups_from_selection(reduced: _Reduced, selected: np.ndarray) -> np.ndarray:
    sizes = np.diff(reduced.member_bounds)
    group_ids = np.repeat(np.arange(sizes.size), sizes)
    return np.bincount(group_ids, weights=selected[reduced.member_order], minlength=sizes.size)


def _solve_components(
    problem: PointCoverProblem,
    reduced: _Reduced,
    model: _Model,
    best: np.ndarray,
    *,
    mip_gap: float,
    remaining: Callable[[], float | None],
    should_stop: ShouldStop,
) -> tuple[float, np.ndarray | None, bool]:
    """The MIP per independent component, warm-started from ``best``, smallest first.

    Returns (sum of proven component bounds, group values, all components optimal).
    """
    n_rows, n_groups = reduced.matrix.shape
    matrix = model.matrix
    n_cols = matrix.shape[1]
    bipartite = sp.bmat([[None, matrix], [matrix.T, None]], format="csr")
    n_comp, labels = connected_components(bipartite, directed=False)
    row_label = labels[: matrix.shape[0]]
    col_label = labels[matrix.shape[0] :]
    warm = np.zeros(n_cols)
    warm[:n_groups] = _groups_from_selection(reduced, best)
    warm = _complete_warm_start(problem, reduced, model, warm)
    sizes = np.bincount(col_label, minlength=n_comp)
    x = warm.copy()
    bound_total = 0.0
    all_optimal = True
    order = np.argsort(sizes, kind="stable")
    total_cols = max(int(sizes.sum()), 1)
    done_cols = 0
    for comp in order.tolist():
        cols = np.flatnonzero(col_label == comp)
        if cols.size == 0:
            continue
        rows = np.flatnonzero(row_label == comp)
        sub = matrix[rows][:, cols]
        left = remaining()
        share = None if left is None else max(left * cols.size / max(total_cols - done_cols, 1),
                                              0.05)  # fmt: skip
        done_cols += cols.size
        if share is not None and left <= 0.05:
            all_optimal = False
            bound_total += _lp_free_bound(model, cols)
            continue
        solution = solve_milp(
            model.cost[cols], sub, model.row_lower[rows], model.row_upper[rows],
            col_lower=model.col_lower[cols], col_upper=model.col_upper[cols],
            integer=model.integer[cols], time_limit=share, mip_gap=mip_gap,
            warm_start=warm[cols], should_stop=should_stop,
        )  # fmt: skip
        if solution.x is not None:
            x[cols] = solution.x
        if math.isfinite(solution.lower_bound):
            bound_total += solution.lower_bound
        else:
            bound_total += _lp_free_bound(model, cols)
        all_optimal &= bool(solution.optimal)
        if _stopped(should_stop):
            all_optimal = False
            break
    return bound_total, x[:n_groups], all_optimal


def _lp_free_bound(model: _Model, cols: np.ndarray) -> float:
    """The trivial bound of a component that got no solver time: costs are >= 0."""
    return float(np.sum(model.cost[cols] * model.col_lower[cols]))


def _complete_warm_start(
    problem: PointCoverProblem, reduced: _Reduced, model: _Model, warm: np.ndarray
) -> np.ndarray:
    """Fill slack and co-occurrence unit columns so the warm start is feasible."""
    n_rows, n_groups = reduced.matrix.shape
    coverage = np.asarray(reduced.matrix @ warm[:n_groups]).ravel()
    offset = n_groups
    if model.n_slack:
        slack_rows = np.flatnonzero(reduced.row_need > 0)
        warm[offset : offset + model.n_slack] = np.maximum(
            reduced.row_need[slack_rows] - coverage[slack_rows], 0
        )
        offset += model.n_slack
    if model.n_units:
        units = _cooccurrence_units(reduced)
        k = np.arange(model.n_units) - np.repeat(np.cumsum(units) - units, units)
        unit_row = np.repeat(np.arange(n_rows), units)
        warm[offset : offset + model.n_units] = (k < coverage[unit_row]).astype(np.float64)
    return warm
