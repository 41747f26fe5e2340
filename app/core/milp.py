"""One way to call HiGHS: a sparse MILP (or its LP relaxation) with a certificate.

Both ILPs of the project -- Eq. (2)/(3) of Havlena et al. and Eq. (2)-(5) of Park et al. --
are covering programs ``min c^T x  s.t.  row_lower <= A x <= row_upper`` over bounded integer
columns. This module builds the HiGHS model from a scipy CSR matrix in one call (no Python loop
over non-zeros), applies the solver's own time limit and gap, passes a warm start, and returns the
incumbent with HiGHS's proven dual bound so callers can report ``optimal`` only when proved.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import highspy
import numpy as np
import scipy.sparse as sp

_INF = highspy.kHighsInf


@dataclass(frozen=True)
class MilpSolution:
    """Result of :func:`solve_milp`.

    ``x`` is the best primal solution found (shape ``(n,)``) or ``None`` when the solver found
    none; ``lower_bound`` is a proven lower bound on the optimum (``-inf`` when none was proved);
    ``optimal`` is true only when HiGHS proved optimality within ``mip_gap``.
    """

    x: np.ndarray | None
    objective: float
    lower_bound: float
    optimal: bool
    status: str
    runtime_s: float
    # LPs only: HiGHS's row duals (shape ``(m,)``) when it has them, so callers can price
    # columns and certify Lagrangian bounds (column generation in app/core/pointcover.py).
    row_dual: np.ndarray | None = None


def solve_milp(
    cost: np.ndarray,
    constraints: sp.csr_matrix,
    row_lower: np.ndarray,
    row_upper: np.ndarray | None = None,
    *,
    col_lower: np.ndarray | None = None,
    col_upper: np.ndarray | None = None,
    integer: bool | np.ndarray = True,
    time_limit: float | None = None,
    mip_gap: float = 1e-6,
    warm_start: np.ndarray | None = None,
    solver: str = "choose",
    should_stop: Callable[[], bool] | None = None,
    on_incumbent: Callable[[np.ndarray], bool] | None = None,
    threads: int = 1,
    highs_options: dict[str, object] | None = None,
    deadline: float | None = None,
) -> MilpSolution:
    """Minimize ``cost @ x`` s.t. ``row_lower <= constraints @ x <= row_upper``, bounded columns.

    ``integer`` marks integer columns (all of them when ``True``; the LP relaxation when
    ``False``). ``solver`` is HiGHS's ``solver`` option for LPs ("ipm" for interior point).
    ``should_stop`` is polled from HiGHS's interrupt callbacks so a cancelled job stops the
    solver cleanly, returning the incumbent and bound reached so far. ``on_incumbent(x)`` is
    called with each improving MIP solution (``(n,)``) as HiGHS finds it; returning true stops
    the solve there (row generation uses both: cuts from every incumbent, an early stop).
    ``highs_options`` are further HiGHS options by name (e.g.
    ``{"ipm_optimality_tolerance": 1e-6}``). ``deadline`` (a ``time.perf_counter()`` value) is
    enforced at HiGHS's interrupt checks on top of ``time_limit``: HiGHS 1.16 overran its own
    60 s limit by up to 13 s on the keyframe city graphs, in its root node (its presolve has
    no such checks, so neither limit can cut that short).
    """
    started = time.perf_counter()
    n_cols = int(cost.shape[0])
    matrix = sp.csr_matrix(constraints, dtype=np.float64)
    n_rows = matrix.shape[0]
    if col_lower is None:
        col_lower = np.zeros(n_cols)
    if col_upper is None:
        col_upper = np.ones(n_cols)
    if row_upper is None:
        row_upper = np.full(n_rows, _INF)

    lp = highspy.HighsLp()
    lp.num_col_ = n_cols
    lp.num_row_ = n_rows
    lp.col_cost_ = np.asarray(cost, dtype=np.float64)
    lp.col_lower_ = np.asarray(col_lower, dtype=np.float64)
    lp.col_upper_ = np.asarray(col_upper, dtype=np.float64)
    lp.row_lower_ = np.asarray(row_lower, dtype=np.float64)
    lp.row_upper_ = np.where(np.isinf(row_upper), _INF, row_upper).astype(np.float64)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    lp.a_matrix_.start_ = matrix.indptr.astype(np.int32)
    lp.a_matrix_.index_ = matrix.indices.astype(np.int32)
    lp.a_matrix_.value_ = matrix.data
    is_mip = integer is not False
    if is_mip:
        mask = np.ones(n_cols, dtype=bool) if integer is True else np.asarray(integer, dtype=bool)
        lp.integrality_ = [
            highspy.HighsVarType.kInteger if flag else highspy.HighsVarType.kContinuous
            for flag in mask
        ]

    options = _SolveOptions(
        is_mip=is_mip,
        threads=threads,
        mip_gap=float(mip_gap),
        solver=solver,
        should_stop=should_stop,
        on_incumbent=on_incumbent,
        highs_options=dict(highs_options or {}),
        deadline=deadline,
    )
    solution = _solve_once(lp, options, warm_start, time_limit, started)
    cost_array = np.asarray(cost, dtype=np.float64)
    if solution.x is not None and is_mip and not _objective_matches(cost_array, solution):
        # HiGHS 1.16 can mis-evaluate a user solution when presolve shifts the objective by an
        # offset (seen on small covering ILPs: the warm start is then returned as "Optimal" with
        # an objective below its true cost, and the search is crippled). Nothing from that run
        # but its feasible point is trusted: solve again without the warm start and keep the
        # better point; the bound is the clean run's only (none when there is no time left).
        true_first = float(cost_array @ solution.x)
        remaining = None if time_limit is None else time_limit - (time.perf_counter() - started)
        retry = None
        if warm_start is not None and (remaining is None or remaining > 0.01):
            retry = _solve_once(lp, options, None, remaining, started)
        candidates = [(true_first, solution.x)]
        if retry is not None and retry.x is not None and _objective_matches(cost_array, retry):
            candidates.append((retry.objective, retry.x))
        objective, x = min(candidates, key=lambda item: item[0])
        lower_bound = min(retry.lower_bound, objective) if retry is not None else -math.inf
        optimal = retry is not None and retry.optimal and objective <= retry.objective + 1e-9
        solution = MilpSolution(
            x=x,
            objective=objective,
            lower_bound=lower_bound,
            optimal=optimal,
            status=retry.status if retry is not None else "Objective mismatch",
            runtime_s=time.perf_counter() - started,
        )
    return solution


def _objective_matches(cost: np.ndarray, solution: MilpSolution) -> bool:
    true_objective = float(cost @ solution.x)
    return abs(true_objective - solution.objective) <= 1e-6 * max(1.0, abs(true_objective))


@dataclass(frozen=True)
class _SolveOptions:
    is_mip: bool
    threads: int
    mip_gap: float
    solver: str
    should_stop: Callable[[], bool] | None
    on_incumbent: Callable[[np.ndarray], bool] | None = None
    highs_options: dict[str, object] = field(default_factory=dict)
    deadline: float | None = None


def _solve_once(
    lp: highspy.HighsLp,
    options: _SolveOptions,
    warm_start: np.ndarray | None,
    time_limit: float | None,
    started: float,
) -> MilpSolution:
    highs = _new_highs()
    highs.setOptionValue("threads", options.threads)
    highs.setOptionValue("mip_rel_gap", options.mip_gap)
    for name, value in options.highs_options.items():  # e.g. looser IPM tolerances
        highs.setOptionValue(name, value)
    if time_limit is not None:
        highs.setOptionValue("time_limit", float(max(time_limit, 0.01)))
    if not options.is_mip and options.solver != "choose":
        highs.setOptionValue("solver", options.solver)
        if options.solver == "ipm":
            # The bound is what we need from the relaxation; crossover to a vertex costs time.
            highs.setOptionValue("run_crossover", "off")
    highs.passModel(lp)
    if warm_start is not None and options.is_mip:
        solution = highspy.HighsSolution()
        solution.col_value = np.asarray(warm_start, dtype=np.float64)
        solution.value_valid = True
        highs.setSolution(solution)
    if (
        options.should_stop is not None
        or options.on_incumbent is not None
        or options.deadline is not None
    ):
        _install_callbacks(highs, options.should_stop, options.on_incumbent, options.deadline)

    highs.run()
    status = highs.getModelStatus()
    info = highs.getInfo()
    x: np.ndarray | None = None
    objective = math.inf
    if info.primal_solution_status == 2:  # kSolutionStatusFeasible
        x = np.asarray(highs.getSolution().col_value, dtype=np.float64)
        objective = float(info.objective_function_value)
    if options.is_mip:
        lower_bound = float(info.mip_dual_bound)
        if not math.isfinite(lower_bound) and status == highspy.HighsModelStatus.kOptimal:
            lower_bound = objective
    elif status == highspy.HighsModelStatus.kOptimal:
        lower_bound = objective
    else:
        lower_bound = -math.inf
    if math.isnan(lower_bound):
        lower_bound = -math.inf
    optimal = status == highspy.HighsModelStatus.kOptimal and x is not None
    row_dual = None
    if not options.is_mip and highs.getSolution().dual_valid:
        row_dual = np.asarray(highs.getSolution().row_dual, dtype=np.float64)
    return MilpSolution(
        x=x,
        objective=objective,
        lower_bound=lower_bound,
        optimal=optimal,
        status=highs.modelStatusToString(status),
        runtime_s=time.perf_counter() - started,
        row_dual=row_dual,
    )


_banner_printed = False
_banner_lock = threading.Lock()


def _new_highs() -> highspy.Highs:
    """A silent HiGHS instance.

    HiGHS prints its copyright banner on stdout when the first instance of a process is made,
    before any option can be set; the CLI writes JSON to stdout, so that first construction runs
    with file descriptor 1 pointed at /dev/null.
    """
    global _banner_printed
    with _banner_lock:  # two threads' first instances must not swap file descriptor 1 at once
        if _banner_printed:
            highs = highspy.Highs()
        else:
            sys.stdout.flush()
            saved = os.dup(1)
            devnull = os.open(os.devnull, os.O_WRONLY)
            try:
                os.dup2(devnull, 1)
                highs = highspy.Highs()
            finally:
                os.dup2(saved, 1)
                os.close(saved)
                os.close(devnull)
            _banner_printed = True
    highs.silent()
    return highs


def _install_callbacks(
    highs: highspy.Highs,
    should_stop: Callable[[], bool] | None,
    on_incumbent: Callable[[np.ndarray], bool] | None,
    deadline: float | None = None,
) -> None:
    """One HiGHS callback: stop when ``should_stop()`` turns true or at ``deadline``
    (``time.perf_counter()``, checked at every interrupt check, it costs nothing); report
    improving solutions."""
    last_poll = [0.0]
    incumbent_stop = [False]
    improving = highspy.cb.HighsCallbackType.kCallbackMipImprovingSolution

    def on_event(callback_type, message, data_out, data_in, user_data):  # noqa: ANN001
        if callback_type == improving:
            # HiGHS 1.16 ignores an interrupt set here; the next interrupt check honours it.
            if on_incumbent is not None and on_incumbent(np.array(data_out.mip_solution)):
                incumbent_stop[0] = True
            return
        if incumbent_stop[0] or (deadline is not None and time.perf_counter() >= deadline):
            data_in.user_interrupt = True
            return
        now = time.monotonic()
        if should_stop is None or now - last_poll[0] < 0.5:  # a poll may hit a database
            return
        last_poll[0] = now
        if should_stop():
            data_in.user_interrupt = True

    highs.setCallback(on_event, None)
    if on_incumbent is not None:
        highs.startCallback(improving)
    for callback in (
        highspy.cb.HighsCallbackType.kCallbackMipInterrupt,
        highspy.cb.HighsCallbackType.kCallbackSimplexInterrupt,
        highspy.cb.HighsCallbackType.kCallbackIpmInterrupt,
    ):
        highs.startCallback(callback)
