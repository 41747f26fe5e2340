"""Keyframe selection: minimum (connected) dominating sets with cover numbers.

Havlena et al., "Optimal Reduction of Large Image Databases for Location Recognition": select the
fewest images such that every image has at least ``k`` selected neighbours in the similarity graph
(``k`` is the cover number; the diagonal of ``A`` is zero, so a selected image needs ``k``
selected neighbours too), and, optionally, the selected images induce a connected subgraph
(a connected dominating set, CDS).

Three methods share the pre-processing (Sec. 2.3: recursive removal of uncoverable vertices) and
report a proven lower bound on the optimum (of Eq. (2); it bounds the CDS as well):

- ``greedy``: Algorithm 1 of the paper with fractional coverage (Sec. 2.2), sequential, as
  compiled numba kernels (``app/core/keyframe_kernels.py``), plus a pruning step of redundant
  picks; components connected greedily with 1- and 2-vertex bridges, the bridge joining the most
  components first. Its bound is a dual-feasible solution of the LP relaxation of Eq. (2).
- ``ilp``: Eq. (2) solved with HiGHS after exact reductions (forced vertices, decomposition into
  connected components), warm-started from a local search on the greedy set, with a
  cutting-plane bound (Chvatal-Gomory cuts on neighbourhoods) for big components; where their
  gap is too wide for HiGHS, a decomposition bound (the cuts' LP split into regions solved as
  MILPs) instead, and the time left to the local search in windows of the graph (on a second
  core, beside the bound work, where the process has one); connected
  with Eq. (3) over the component pairs of a maximum spanning tree weighted as in Sec. 2.1.
- ``exact``: beyond the paper, the minimum CDS itself: Eq. (2) plus vertex-separator
  (connectivity) cuts, added lazily where the chosen set is disconnected and re-solved
  (row generation as in Gendron et al., IJOC 2014 / Buchanan et al., IJOC 2015; every
  disconnected incumbent is cut off as HiGHS finds it).

Vertices are handled in index space; :func:`select_keyframes` maps them back to the ids.
See ``docs/keyframes.md`` for the choices made and their reasons.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import minimum_spanning_tree

from app.core import keyframe_kernels
from app.core.errors import InputError
from app.core.graph import (
    SimilarityGraph,
    connected_components,
    gather_neighbours,
    induced_subgraph,
    uncoverable_vertices,
)
from app.core.milp import solve_milp

METHODS = ("greedy", "ilp", "exact")

ShouldStop = Callable[[], bool] | None
Progress = Callable[[float, str], None] | None

# An LP/MIP bound b proves an integer optimum >= ceil(b); the tolerance absorbs solver round-off.
_BOUND_TOLERANCE = 1e-6
_INT64 = np.dtype(np.int64)


@dataclass
class KeyframeSelection:
    """The selected keyframes with their certificate.

    ``selected`` = ``dominating_set`` + ``connectors`` (ids). ``lower_bound`` is a proven lower
    bound on the optimum of the problem solved: the minimum CDS when ``connect`` (per graph
    component), else the minimum dominating set. ``optimal`` is true only when
    ``size == lower_bound``. ``selected_components[i]`` is the number of components of the
    selection inside graph component ``i`` (1 each when connected).
    """

    selected: list[str]
    dominating_set: list[str]
    connectors: list[str]
    removed: list[str]
    graph_components: int
    selected_components: list[int]
    lower_bound: int
    dominating_set_lower_bound: int
    dominating_set_optimal: bool
    optimal: bool
    status: str
    method: str
    cover_number: int
    connect: bool
    num_vertices: int
    num_edges: int
    self_loops_ignored: int
    duplicate_edges_ignored: int
    runtime_s: float
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def size(self) -> int:
        return len(self.selected)

    @property
    def gap(self) -> float:
        """Relative gap ``(size - lower_bound) / size`` (0 for an empty selection)."""
        return (self.size - self.lower_bound) / self.size if self.size else 0.0

    def to_dict(self) -> dict:
        """Exactly the JSON ``slimloc reduce-images`` prints."""
        return {
            "selected": list(self.selected),
            "size": self.size,
            "dominating_set_size": len(self.dominating_set),
            # The price of connectivity; for "exact" the CDS need not contain the DS.
            "connectors_added": self.size - len(self.dominating_set),
            "connectors": list(self.connectors),
            "removed": list(self.removed),
            "graph_components": self.graph_components,
            "selected_components": list(self.selected_components),
            "lower_bound": self.lower_bound,
            "gap": round(self.gap, 6),
            "optimal": self.optimal,
            "status": self.status,
            "dominating_set_lower_bound": self.dominating_set_lower_bound,
            "dominating_set_optimal": self.dominating_set_optimal,
            "method": self.method,
            "cover_number": self.cover_number,
            "connect": self.connect,
            "vertices": self.num_vertices,
            "edges": self.num_edges,
            "self_loops_ignored": self.self_loops_ignored,
            "duplicate_edges_ignored": self.duplicate_edges_ignored,
            "runtime_s": round(self.runtime_s, 4),
            "timings_s": {name: round(value, 4) for name, value in self.timings_s.items()},
        }


def select_keyframes(
    graph: SimilarityGraph,
    *,
    cover_number: int = 1,
    method: str = "greedy",
    connect: bool = True,
    time_limit: float | None = None,
    mip_gap: float = 1e-4,
    should_stop: ShouldStop = None,
    progress: Progress = None,
) -> KeyframeSelection:
    """Select keyframes of ``graph`` (Havlena et al.; see the module docstring for methods).

    ``time_limit`` (seconds, wall clock) bounds the whole call: pre-processing, local search,
    cutting planes, the HiGHS solves or decomposition bounds and the search in windows share it;
    ``mip_gap`` (relative) is HiGHS's. At the limit (or when ``should_stop()`` turns true) the best
    solution found is returned with its proven bound and ``optimal=False``, never an error
    (``should_stop`` is polled from the ILP's solver and search threads too: it must be
    thread-safe, as a ``threading.Event.is_set`` is). A
    disconnected graph has no CDS: the selection is connected inside each connected component.
    ``cover_number`` >= 1.
    """
    started = time.perf_counter()
    _validate(cover_number, method, time_limit, mip_gap)
    clock = _Clock(started, time_limit, should_stop)
    timings: dict[str, float] = {}
    _report(progress, 0.0, "pre-processing")

    removed_mask = uncoverable_vertices(graph.adjacency, cover_number)
    kept = np.flatnonzero(~removed_mask)
    local = _LocalGraph.from_adjacency(induced_subgraph(graph.adjacency, kept))
    timings["preprocess"] = time.perf_counter() - started

    mark = time.perf_counter()
    _report(progress, 0.05, "greedy dominating set")
    greedy_set = greedy_dominating_set(local.indptr, local.indices, cover_number, prune=True)
    timings["greedy"] = time.perf_counter() - mark

    mark = time.perf_counter()
    forced, residual = forced_vertices(local, cover_number)
    ds_bound = _dual_bound_per_component(local, forced, residual)
    timings["bound"] = time.perf_counter() - mark
    stopped_early = False

    if method == "greedy":
        dominating = greedy_set
    else:
        mark = time.perf_counter()
        _report(progress, 0.08, "local search")
        remaining = clock.remaining()
        # With two cores and a time limit, a big component's search starts on a thread of its
        # own beside its bound work (:func:`ilp_dominating_set`): searched here first, the
        # other core would wait for it (8 % of the call: ~5 s of a 60 s call on a city graph).
        searched_beside = np.zeros(local.n, dtype=bool)
        if remaining is not None and _THREADS > 1:
            searched_beside = _cut_components(local, forced, residual)[local.component]
        searched = local_search_dominating_set(
            local.indptr,
            local.indices,
            cover_number,
            greedy_set,
            fixed=forced | searched_beside,
            time_budget=math.inf if remaining is None else _SEARCH_TIME_SHARE * remaining,
            max_steps=_SEARCH_STEPS_PER_VERTEX * local.n if remaining is None else None,
            should_stop=clock.should_stop_now,
        )
        timings["local_search"] = time.perf_counter() - mark
        mark = time.perf_counter()
        _report(progress, 0.1, "ILP dominating set (Eq. 2)")
        dominating, ilp_bound, stopped_early = ilp_dominating_set(
            local,
            cover_number,
            forced,
            residual,
            searched,
            clock=clock,
            mip_gap=mip_gap,
            time_share=_BOUND_TIME_SHARE_BEFORE_CONNECT if connect else 1.0,
        )
        ds_bound = np.maximum(ds_bound, ilp_bound)
        timings["ilp"] = time.perf_counter() - mark
        unproved = local.count_per_component(dominating) > ds_bound
        remaining = clock.remaining()
        if remaining is not None and np.any(unproved) and not clock.out_of_time():
            # The time left goes to the search again, in windows of the components still
            # unproved (those HiGHS would not close are left to it), all of it unless a
            # connection has to follow.
            mark = time.perf_counter()
            _report(progress, 0.5, "local search in windows")
            dominating = search_in_windows(
                local.indptr,
                local.indices,
                cover_number,
                dominating,
                fixed=forced | ~unproved[local.component],
                time_budget=remaining * (_WINDOW_TIME_SHARE_BEFORE_CONNECT if connect else 1.0),
                should_stop=clock.should_stop_now,
            )
            timings["window_search"] = time.perf_counter() - mark
    ds_sizes = local.count_per_component(dominating)
    ds_optimal = bool(np.all(ds_sizes == ds_bound))

    connectors = np.zeros(local.n, dtype=bool)
    bound = ds_bound.copy()
    proved = ds_optimal
    if connect:
        mark = time.perf_counter()
        _report(progress, 0.6, "connecting components")
        if method == "greedy":
            connectors[greedy_connect(local.indptr, local.indices, dominating)] = True
        else:
            connectors[bridge_ilp_connect(local, dominating, clock=clock, mip_gap=mip_gap)] = True
        timings["connect"] = time.perf_counter() - mark
        selected = dominating | connectors
        if method == "exact":
            mark = time.perf_counter()
            _report(progress, 0.7, "exact connected dominating set (separator cuts)")
            # The greedy CDS is sometimes smaller than the ILP's: start from the better one.
            greedy_cds = greedy_set.copy()
            greedy_cds[greedy_connect(local.indptr, local.indices, greedy_set)] = True
            selected, cds_bound, stopped_exact = exact_connected_dominating_set(
                local,
                cover_number,
                forced,
                dominating,
                [selected, greedy_cds],
                ds_bound,
                clock=clock,
                mip_gap=mip_gap,
            )
            stopped_early = stopped_early or stopped_exact
            bound = np.maximum(bound, cds_bound)
            connectors = selected & ~dominating
            timings["exact"] = time.perf_counter() - mark
        proved = bool(np.all(local.count_per_component(selected) == bound))
    else:
        selected = dominating

    selected_components = local.selection_components(selected)
    lower_bound = int(bound.sum())
    size = int(np.count_nonzero(selected))
    optimal = proved and size == lower_bound
    if optimal:
        status = "optimal"
    elif clock.should_stop_now():
        status = "stopped"
    elif method == "greedy":
        status = "heuristic"
    elif stopped_early or clock.expired():
        status = "time_limit"
    else:
        status = "not_proved"
    _report(progress, 1.0, "done")
    ids = graph.ids
    return KeyframeSelection(
        selected=[ids[i] for i in kept[np.flatnonzero(selected)]],
        dominating_set=[ids[i] for i in kept[np.flatnonzero(dominating)]],
        connectors=[ids[i] for i in kept[np.flatnonzero(connectors & ~dominating)]],
        removed=[ids[i] for i in np.flatnonzero(removed_mask)],
        graph_components=local.num_components,
        selected_components=selected_components,
        lower_bound=lower_bound,
        dominating_set_lower_bound=int(ds_bound.sum()),
        dominating_set_optimal=ds_optimal,
        optimal=optimal,
        status=status,
        method=method,
        cover_number=cover_number,
        connect=connect,
        num_vertices=graph.num_vertices,
        num_edges=graph.num_edges,
        self_loops_ignored=graph.self_loops_ignored,
        duplicate_edges_ignored=graph.duplicate_edges_ignored,
        runtime_s=time.perf_counter() - started,
        timings_s=timings,
    )


# --- shared plumbing -----------------------------------------------------------------------


def _validate(cover_number: int, method: str, time_limit: float | None, mip_gap: float) -> None:
    if isinstance(cover_number, bool) or not isinstance(cover_number, int | np.integer):
        raise InputError(f"must be an integer >= 1, got {cover_number!r}", field="cover_number")
    if cover_number < 1:
        raise InputError(f"must be >= 1, got {cover_number}", field="cover_number")
    if method not in METHODS:
        raise InputError(
            f"unknown method {method!r}; accepted: {', '.join(METHODS)}", field="method"
        )
    if time_limit is not None and not (time_limit > 0 and math.isfinite(time_limit)):
        raise InputError(
            f"must be a positive number of seconds, got {time_limit}", field="time_limit"
        )
    if not (mip_gap >= 0 and math.isfinite(mip_gap)):
        raise InputError(f"must be a number >= 0, got {mip_gap}", field="mip_gap")


def _report(progress: Progress, fraction: float, stage: str) -> None:
    if progress is not None:
        progress(fraction, stage)


# Seconds of the time limit kept back from the solvers for what follows them (HiGHS stops a
# little after its own limit; mapping back to ids); at most this share of the limit.
_FINISH_RESERVE_S = 0.5
_FINISH_RESERVE_SHARE = 0.02


class _Clock:
    """The shared deadline of one selection and the cancellation poll.

    ``remaining()`` is what the solvers may still use: the time to the deadline less a small
    reserve, so that the whole call, not only its solves, ends within ``time_limit``.
    """

    def __init__(self, started: float, time_limit: float | None, should_stop: ShouldStop):
        self.deadline = None if time_limit is None else started + time_limit
        self.reserve = (
            0.0
            if time_limit is None
            else min(_FINISH_RESERVE_S, _FINISH_RESERVE_SHARE * time_limit)
        )
        self.should_stop = should_stop
        self._stopped = False

    def remaining(self) -> float | None:
        if self.deadline is None:
            return None
        return max(self.deadline - self.reserve - time.perf_counter(), 0.0)

    def solver_deadline(self) -> float | None:
        """The ``time.perf_counter()`` at which a solver must have stopped (HiGHS overruns
        its own ``time_limit`` at times: :func:`solve_milp` enforces this from callbacks)."""
        return None if self.deadline is None else self.deadline - self.reserve

    def expired(self) -> bool:
        return self.deadline is not None and time.perf_counter() >= self.deadline

    def should_stop_now(self) -> bool:
        if not self._stopped and self.should_stop is not None and self.should_stop():
            self._stopped = True
        return self._stopped

    def out_of_time(self) -> bool:
        return self.expired() or self.should_stop_now()


@dataclass
class _LocalGraph:
    """The pre-processed graph in CSR structure, with its connected components."""

    adjacency: sp.csr_matrix  # (n, n) float64, 1.0 per edge
    indptr: np.ndarray  # (n + 1,) int64
    indices: np.ndarray  # (2m,) int64
    num_components: int
    component: np.ndarray  # (n,) int64 component label

    @classmethod
    def from_adjacency(cls, adjacency: sp.csr_matrix) -> _LocalGraph:
        binary = sp.csr_matrix(
            (np.ones(adjacency.nnz), adjacency.indices, adjacency.indptr), shape=adjacency.shape
        )
        binary.sort_indices()
        count, labels = connected_components(binary)
        return cls(
            adjacency=binary,
            indptr=binary.indptr.astype(np.int64),
            indices=binary.indices.astype(np.int64),
            num_components=count,
            component=labels,
        )

    @property
    def n(self) -> int:
        return int(self.indptr.size - 1)

    @property
    def degree(self) -> np.ndarray:
        return np.diff(self.indptr)

    def count_per_component(self, mask: np.ndarray) -> np.ndarray:
        return np.bincount(self.component[mask], minlength=self.num_components)

    def component_vertices(self) -> list[np.ndarray]:
        order = np.argsort(self.component, kind="stable")
        bounds = np.searchsorted(self.component[order], np.arange(self.num_components + 1))
        return [order[bounds[c] : bounds[c + 1]] for c in range(self.num_components)]

    def selection_components(self, mask: np.ndarray) -> list[int]:
        """Number of components of the subgraph induced by ``mask``, per graph component."""
        chosen = np.flatnonzero(mask)
        counts = np.zeros(self.num_components, dtype=np.int64)
        if chosen.size:
            _, labels = connected_components(induced_subgraph(self.adjacency, chosen))
            first = np.unique(labels, return_index=True)[1]
            np.add.at(counts, self.component[chosen[first]], 1)
        return counts.tolist()


def _ceil_bound(value: float) -> int:
    return int(math.ceil(value - _BOUND_TOLERANCE)) if math.isfinite(value) else 0


# --- greedy (Sec. 2.2, Algorithm 1) --------------------------------------------------------


def _csr_arrays(indptr: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The int64, contiguous CSR arrays the compiled kernels are typed by (no copy if they are).

    Checked by hand: on 100-vertex graphs the whole greedy takes a few microseconds, and a
    generic conversion costs a good part of that.
    """
    if not (type(indptr) is np.ndarray and indptr.dtype == _INT64 and indptr.flags.c_contiguous):
        indptr = np.ascontiguousarray(indptr, dtype=np.int64)
    if not (type(indices) is np.ndarray and indices.dtype == _INT64 and indices.flags.c_contiguous):
        indices = np.ascontiguousarray(indices, dtype=np.int64)
    return indptr, indices


def greedy_dominating_set(
    indptr: np.ndarray, indices: np.ndarray, cover_number: int, *, prune: bool = False
) -> np.ndarray:
    """Algorithm 1, step II of Havlena et al. with fractional coverage; returns a mask ``(n,)``.

    ``need[v]`` is how many more selected neighbours ``v`` needs; the gain of a vertex is
    ``sum(need[N(v)])`` (each not fully covered neighbour counts as many times as it still
    needs). Picking ``v`` lowers ``need`` on ``N(v)`` only (not on ``v``: the diagonal of ``A``
    is zero). The vertex with the largest gain is picked; ties go to the smallest index. This
    is the plain sequential rule, compiled (:func:`keyframe_kernels.greedy_cover_order`: exact
    integer gains, a lazy max-heap). Every vertex needs ``>= cover_number`` neighbours (run
    ``uncoverable_vertices`` first).

    ``prune`` adds a step that is not in the paper: the picks are tried in reverse pick order
    (the last, lowest-gain pick first) and each is dropped when every neighbour keeps
    ``>= cover_number`` selected neighbours without it, which leaves a minimal dominating set
    inside the greedy one (:func:`keyframe_kernels.prune_redundant`).
    """
    indptr, indices = _csr_arrays(indptr, indices)
    return keyframe_kernels.greedy_dominating_mask(indptr, indices, int(cover_number), prune)


# Steps without a smaller set after which the local search stops, per vertex: on the 6k-vertex
# city graphs ~6M steps, several seconds, so there the time budget still decides.
_SEARCH_STALL_STEPS_PER_VERTEX = 1000
# Steps per compiled slice between looks at the clock: a slice costs ~ steps * degree^2
# operations, a few milliseconds on the 6k-vertex city graphs (average degree ~40).
_SEARCH_SLICE_STEPS = 2000


def local_search_dominating_set(
    indptr: np.ndarray,
    indices: np.ndarray,
    cover_number: int,
    start: np.ndarray,
    *,
    fixed: np.ndarray | None = None,
    time_budget: float,
    max_steps: int | None = None,
    seed: int = 0,
    should_stop: ShouldStop = None,
) -> np.ndarray:
    """A smaller dominating set with cover number ``k`` from a feasible ``start`` (mask ``(n,)``).

    Weighted swap search with configuration checking, as for vertex cover (NuMVC, Cai et al.,
    JAIR 2013) and dominating sets (CC2FS, Wang et al., 2017), with the zero diagonal of
    Eq. (2): redundant members are dropped (loss 0), then the search works one below the best
    size found with 1-for-1 swaps, each 2-for-1 improvement appearing as the drop that makes the
    set feasible again; row weights are the perturbation (:func:`keyframe_kernels
    .local_search_steps`). Runs for ``time_budget`` seconds or ``max_steps`` steps, whichever
    ends first, or until ``_SEARCH_STALL_STEPS_PER_VERTEX`` steps per free vertex brought no
    smaller set;
    ``fixed`` vertices keep their value in ``start`` (forced ones stay selected; outside a
    window of :func:`search_in_windows`, unselected ones stay out). Never larger
    than ``start``; repeatable for a given ``seed`` and step count.
    """
    if fixed is not None and np.all(fixed):
        return np.asarray(start, dtype=bool).copy()
    indptr, indices = _csr_arrays(indptr, indices)
    state = _SearchState(indptr, indices, cover_number, start, fixed, seed=seed)
    deadline = time.perf_counter() + time_budget
    steps_left = max_steps if max_steps is not None else np.iinfo(np.int64).max
    # A search that has not improved for this long has converged: on a small graph the time
    # share alone would keep it spinning for seconds (8.9 s of a 30 s limit on 22 images).
    stall_limit = _SEARCH_STALL_STEPS_PER_VERTEX * state.num_free
    best_size, stalled = int(state.best.sum()), 0
    while steps_left > 0 and time.perf_counter() < deadline and stalled < stall_limit:
        if should_stop is not None and should_stop():
            break
        steps = min(_SEARCH_SLICE_STEPS, steps_left)
        state.run(steps)
        steps_left -= steps
        size = int(state.best.sum())
        stalled = 0 if size < best_size else stalled + steps
        best_size = min(best_size, size)
    return state.best


class _SearchState:
    """The arrays of one run of :func:`keyframe_kernels.local_search_steps` (see the comment
    above its ``_SEARCH_SELECTED``), set up from a feasible ``start`` with ``fixed`` vertices
    fixed: unit row weights, scores from scratch, the compiled generator seeded with ``seed``.
    """

    def __init__(
        self,
        indptr: np.ndarray,
        indices: np.ndarray,
        cover_number: int,
        start: np.ndarray,
        fixed: np.ndarray | None,
        *,
        seed: int,
    ):
        n = int(indptr.size - 1)
        start = np.asarray(start, dtype=bool)
        fixed_mask = np.zeros(n, dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool)
        count = np.bincount(indices, weights=np.repeat(start, np.diff(indptr)), minlength=n)
        self.count = count.astype(np.int64)
        if np.any(self.count < cover_number):
            raise ValueError("the start of the local search must be a feasible dominating set")
        self.indptr, self.indices, self.cover_number, self.n = indptr, indices, cover_number, n
        self.num_free = int(np.count_nonzero(~fixed_mask))
        self.flags = np.zeros((n, 2), dtype=np.int8)
        self.flags[:, 0] = start
        self.flags[:, 1] = fixed_mask
        self.weight = np.ones(n, dtype=np.int64)
        self.loss = np.zeros(n, dtype=np.int64)
        self.gain = np.zeros(n, dtype=np.int64)
        keyframe_kernels.search_scores(
            indptr, indices, cover_number, self.count, self.weight, self.loss, self.gain
        )
        # Only the members that may be dropped are listed (the kernel scans them every step):
        # in a window of the graph, a few dozen of the hundreds selected.
        chosen = np.flatnonzero(start & ~fixed_mask)
        self.members = np.zeros(n, dtype=np.int64)
        self.members[: chosen.size] = chosen
        self.member_position = np.full(n, -1, dtype=np.int64)
        self.member_position[chosen] = np.arange(chosen.size)
        self.short = np.zeros(n, dtype=np.int64)
        self.short_position = np.full(n, -1, dtype=np.int64)
        self.changed_at = np.zeros(n, dtype=np.int64)
        self.touched_at = np.ones(n, dtype=np.int64)
        self.best = start.copy()
        self.counters = np.array([0, chosen.size, 0, chosen.size, n], dtype=np.int64)
        keyframe_kernels.seed_search(seed)

    def run(self, steps: int) -> None:
        """``steps`` more steps of the search; :attr:`best` keeps the smallest set seen."""
        keyframe_kernels.local_search_steps(
            self.indptr,
            self.indices,
            int(self.cover_number),
            steps,
            self.flags,
            self.counters,
            self.count,
            self.weight,
            self.loss,
            self.gain,
            self.changed_at,
            self.touched_at,
            self.members,
            self.member_position,
            self.short,
            self.short_position,
            self.best,
        )


# The search after the ILP's bounds works in windows: breadth-first balls of this many
# vertices around random centres, everything outside them fixed, this many steps per window
# vertex each (city seeds 1 and 2, k = 2, 35 s from the 5 s set: 523 and 531 where the search
# on the whole graph reached 524 and 532 in the same 40 s; windows of 400 vertices: 534).
_WINDOW_VERTICES = 1000
_WINDOW_STEPS_PER_VERTEX = 100


def search_in_windows(
    indptr: np.ndarray,
    indices: np.ndarray,
    cover_number: int,
    start: np.ndarray,
    *,
    fixed: np.ndarray | None = None,
    time_budget: float,
    seed: int = 0,
    should_stop: ShouldStop = None,
) -> np.ndarray:
    """:func:`local_search_dominating_set` in one window of the graph after another.

    A window is a breadth-first ball of ``_WINDOW_VERTICES`` vertices (the last layer cut at
    random) around a random centre; the search runs there for ``_WINDOW_STEPS_PER_VERTEX``
    steps per window vertex with every vertex outside it fixed, so all its swaps (and its row
    weights) work on one neighbourhood, which the search on the whole graph visits only now
    and then. ``fixed`` vertices never change. Runs until ``time_budget`` seconds are spent;
    never larger than the feasible ``start``; repeatable for a given ``seed`` and budget.
    """
    indptr, indices = _csr_arrays(indptr, indices)
    n = int(indptr.size - 1)
    best = np.asarray(start, dtype=bool).copy()
    fixed_mask = np.zeros(n, dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool)
    centres = np.flatnonzero(~fixed_mask)
    if centres.size == 0:
        return best
    rng = np.random.default_rng(seed)
    deadline = time.perf_counter() + time_budget
    window = 0
    while time.perf_counter() < deadline and not (should_stop is not None and should_stop()):
        inside = _ball(indptr, indices, int(rng.choice(centres)), _WINDOW_VERTICES, rng)
        inside &= ~fixed_mask
        window += 1
        best = local_search_dominating_set(
            indptr,
            indices,
            cover_number,
            best,
            fixed=~inside,
            time_budget=max(deadline - time.perf_counter(), 0.0),
            max_steps=_WINDOW_STEPS_PER_VERTEX * int(np.count_nonzero(inside)),
            seed=seed + window,
            should_stop=should_stop,
        )
    return best


def _ball(
    indptr: np.ndarray, indices: np.ndarray, centre: int, size: int, rng: np.random.Generator
) -> np.ndarray:
    """Mask ``(n,)`` of the ``size`` vertices nearest ``centre`` (breadth-first; ties in the
    last layer at random), or its whole component when smaller."""
    n = int(indptr.size - 1)
    inside = np.zeros(n, dtype=bool)
    inside[centre] = True
    frontier = np.array([centre], dtype=np.int64)
    count = 1
    while count < size and frontier.size:
        _, around = gather_neighbours(indptr, indices, frontier)
        layer = np.unique(around[~inside[around]])
        if count + layer.size > size:
            layer = rng.permutation(layer)[: size - count]
        inside[layer] = True
        count += layer.size
        frontier = layer
    return inside


def greedy_connect(indptr: np.ndarray, indices: np.ndarray, in_set: np.ndarray) -> np.ndarray:
    """Connect the components of a dominating set greedily (Sec. 2.2, Algorithm 1 step III).

    Candidates are 1-vertex bridges (a vertex outside the set) and 2-vertex bridges (an edge
    outside the set); the gain of a bridge is the number of distinct set components it touches.
    The bridge with the largest gain is added first; ties go to 1-vertex bridges, then to the
    smallest vertex index, then to the smallest partner index. Compiled
    (:func:`keyframe_kernels.greedy_connect_order`: union-find components, a lazy max-heap whose
    stored gains stay upper bounds). Because the set dominates, components two or three edges
    apart always exist until each graph component holds one (Guha and Khuller), so the result is
    connected per component. Returns the added vertex indices, in order.
    """
    indptr, indices = _csr_arrays(indptr, indices)
    in_set = np.ascontiguousarray(in_set, dtype=np.bool_)
    return keyframe_kernels.greedy_connect_order(indptr, indices, in_set)


def _label_table(
    indptr: np.ndarray,
    indices: np.ndarray,
    in_set: np.ndarray,
    label: np.ndarray,
    vertices: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique ``(position in vertices, label)`` pairs, ``((t,), (t,))``.

    ``L(v)``, the set components adjacent to each of ``vertices`` (``label[w]`` for set
    neighbours ``w``), read through the edges into the set only.
    """
    n = int(indptr.size - 1)
    owner, around = gather_neighbours(indptr, indices, vertices)
    into_set = in_set[around]
    keys = np.unique(owner[into_set] * (n + 1) + label[around[into_set]])
    return keys // (n + 1), keys % (n + 1)


def _binary(indptr: np.ndarray, indices: np.ndarray) -> sp.csr_matrix:
    n = int(indptr.size - 1)
    return sp.csr_matrix((np.ones(indices.size), indices, indptr), shape=(n, n))


# --- exact reductions and bounds ---------------------------------------------------------


def forced_vertices(graph: _LocalGraph, cover_number: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices in every feasible solution of Eq. (2), and the demand left for the others.

    A vertex whose free neighbours are exactly as many as it still needs forces all of them
    (the first round: a vertex with exactly ``k`` neighbours forces its whole neighbourhood);
    repeated to a fixed point. Returns ``(forced (n,) bool, residual (n,) int64)``, where
    ``residual[v] = max(k - #forced neighbours, 0)``.
    """
    n = graph.n
    forced = np.zeros(n, dtype=bool)
    degree = graph.degree
    while True:
        forced_neighbours = (graph.adjacency @ forced.astype(np.float64)).astype(np.int64)
        residual = np.maximum(cover_number - forced_neighbours, 0)
        tight = (residual > 0) & (degree - forced_neighbours == residual)
        if not np.any(tight):
            return forced, residual
        _, around = gather_neighbours(graph.indptr, graph.indices, np.flatnonzero(tight))
        newly = around[~forced[around]]
        if newly.size == 0:
            return forced, residual
        forced[newly] = True


def _dual_bound_per_component(
    graph: _LocalGraph, forced: np.ndarray, residual: np.ndarray
) -> np.ndarray:
    """A proven lower bound per component: forced vertices + a dual-feasible LP solution.

    For the residual covering LP (rows with demand left, free columns), ``y_v = 1 / max_{u in
    N(v), u free} deg'(u)`` (``deg'`` = number of demanding neighbours) satisfies every column's
    dual constraint ``sum_{v in N(u)} y_v <= 1``, so ``sum residual_v * y_v`` bounds Eq. (2)'s
    LP relaxation from below. O(edges), no solver.
    """
    active = residual > 0
    free = ~forced
    if graph.n == 0:
        return np.zeros(graph.num_components, dtype=np.int64)
    rows = np.repeat(np.arange(graph.n), graph.degree)
    demand_degree = np.bincount(
        graph.indices, weights=active[rows].astype(np.float64), minlength=graph.n
    )
    column_degree = np.where(free[graph.indices], demand_degree[graph.indices], 0.0)
    row_max = np.maximum.reduceat(column_degree, graph.indptr[:-1])  # every row is non-empty
    dual = np.where(active & (row_max > 0), residual / np.maximum(row_max, 1.0), 0.0)
    per_component = np.bincount(graph.component, weights=dual, minlength=graph.num_components)
    forced_count = np.bincount(graph.component[forced], minlength=graph.num_components)
    return np.array(
        [f + _ceil_bound(b) for f, b in zip(forced_count, per_component, strict=True)],
        dtype=np.int64,
    )


# --- ILP (Sec. 2.1, Eq. (2) and (3)) -------------------------------------------------------

# The local search before the ILP: this share of the time left; without a time limit, this
# many steps per vertex instead (so a run is repeatable). On the 6k-image city graphs it finds
# 15-17% smaller sets than greedy in ~2 s; what it gains later the search in windows after the
# ILP gains faster (60 s, k = 2, seeds 1 and 2: 521 / 529 with this share, 523 / 533 with 0.15).
# On two cores a big component gets it on the thread of its search in windows (_WindowSearchThread).
_SEARCH_TIME_SHARE = 0.08
_SEARCH_STEPS_PER_VERTEX = 50
# Components with at least this many free columns get the cutting-plane bound first (HiGHS's
# root LP, dual simplex, can take most of a minute on the city graphs, and until it ends its MIP
# bound is nothing; an interior-point LP takes seconds), with at most this share of their time
# (at k = 2 the rounds stop gaining after ~9-15 s; at k = 1, with ~13k cuts, each LP takes
# 6-12 s and 40 % of a 60 s call left a bound of 254 where 70 % gives 257, city seed 0).
_CUTTING_PLANE_MIN_COLUMNS = 1000
_CUTTING_PLANE_TIME_SHARE = 0.7
# Rounds stop when one raises the bound by less than this. With the {0, 1/2}-cuts the rounds
# keep gaining 0.03-0.3 each (city seed 10, k = 2: 0.05-0.1 per 3.5 s round after the tenth),
# at least what the regions would prove in that time (~0.02 a second), so only the time
# share ends them in practice.
_CUTTING_PLANE_MIN_GAIN = 0.02
# A round past the cuts' share still runs, in the time the regions would get, when the round
# before gained at least this: each round gains a fifth to a quarter of the one before, and the
# regions gain 0.5-2 images in 20 s. At k = 1 the rounds' LPs take 4, 15 and 21 s (city seed
# 7, ~6k rows and up to 8.5k cuts), their bounds 230.9, 245.2, 248.1: on a machine where the
# third does not fit in 70 % of the time, the call's bound was 251, with the late round 254
# (255 on a faster machine, where it fits). The share is of the bound work's time (none is
# late when a connection follows: 90 % of its three quarters is less than the 70 %).
_CUTTING_PLANE_LATE_MIN_GAIN = 4.0
_CUTTING_PLANE_LATE_TIME_SHARE = 0.9
# The greedy sets of the separation stop at this many rows; each seed row starts this many
# sets, with different first picks (city seed 2, 40 s: bound 274.7 -> 275.5 at k = 1,
# 499.2 -> 499.5 at k = 2).
_CUT_MAX_ROWS = 64
_CUT_BRANCHES = 3
# The {0, 1/2}-cuts of each round (issue 16, eleventh round; :func:`half_cut_rows`): sets of up
# to this many LP rows, this many first picks per start row. A column with min(x, 1 - x) below
# _HALF_CUT_INTEGRAL counts as integral (its parity is free), and a cut is kept when violated by
# more than _HALF_CUT_MIN_VIOLATION. On a 1,000-image ball of city seed 10 (k = 2) twelve rounds
# raise the bound from 100.84 to 101.70, past HiGHS's root (101.50) and its 60 s of branching
# (101.63); in a 60 s call on the whole scene, 13 rounds raise it from 442.79 to 449.78, where
# the neighbourhood cuts alone stopped at 447.19 after four.
_HALF_CUT_MAX_ROWS = 20
_HALF_CUT_BRANCHES = 3
_HALF_CUT_INTEGRAL = 1e-6
_HALF_CUT_MIN_VIOLATION = 1e-4
_HALF_CUT_MAX_PER_ROUND = 1000
# Cuts whose dual in a round's LP is at most this are dropped before the next (interior-point
# duals without crossover are rarely exactly zero: with "> 0" the LP of city seed 10 grew to
# 10.7k rows by the sixteenth round, its solves from 1.2 s to 5.5 s).
_CUT_MIN_DUAL = 1e-9
# HiGHS gets a big component only when the gap after the cuts is at most this many images or
# this share of the set: on the 6k-image city graphs (gaps of 20-35 images, 4-7 %) it raised
# the bound by at most one image in 25-50 s and never found a smaller set, while the
# decomposition bound gains two (k = 2) and the search finds smaller sets; the street graphs
# (gaps of 0-1) it solves in a second or two.
_HIGHS_MAX_GAP_IMAGES = 2
_HIGHS_MAX_GAP_SHARE = 0.01
# On one core, the decomposition bound gets at most this share of a big component's time after
# the cuts (city seed 2, k = 2: +1.9 images over the cuts' bound in 17 s, +2.1 in 48 s), the
# search in windows the rest. On two, the search runs beside the cuts and the decomposition for
# the component's whole share (:class:`_WindowSearchThread`) and the decomposition gets all the
# share the cuts leave.
_DECOMPOSITION_TIME_SHARE = 0.35
# The search after the ILP gets this share of the time left when a connection follows.
_WINDOW_TIME_SHARE_BEFORE_CONNECT = 0.5
# A big component's bound work and the search beside it get this share of its time when a
# connection follows (city seed 3, 60 s, k = 1 / 2: with 0.5, DS bounds 281 / 508 against 282 /
# 509 with the regions on two threads for 35 % of the time after the cuts, as the regions had
# half the thread-seconds; the connection takes 0.1-0.2 s there).
_BOUND_TIME_SHARE_BEFORE_CONNECT = 0.75
# Threads of a big component's ILP: the two cores of the issue-16 target where the process has
# them, one for the bound work, one for the search in windows beside it (city seeds 0-7, k = 2,
# 60 s: sets smaller by 0-2 images, 1 on average, bounds the same, against the decomposition's
# regions solved two at a time and the search after them; HiGHS releases the GIL while it
# runs). The search in windows on two threads, two windows at a time two hops apart, found no
# smaller sets (seed 5: 531-533 either way in 30 s).
_THREADS = min(
    2,
    len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1,
)


def ilp_dominating_set(
    graph: _LocalGraph,
    cover_number: int,
    forced: np.ndarray,
    residual: np.ndarray,
    warm_start: np.ndarray,
    *,
    clock: _Clock,
    mip_gap: float,
    time_share: float = 1.0,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Eq. (2) of Havlena et al. per connected component, after the exact reductions.

    Forced vertices are fixed (not passed to HiGHS), rows they satisfy dropped, and each component
    is its own MILP warm-started from ``warm_start`` (a feasible set: the local search's); HiGHS's
    answer replaces it only when no larger. A component with at least ``_CUTTING_PLANE_MIN_COLUMNS``
    free columns first gets :func:`cutting_plane_bound` (its cuts join the MILP, its bound the
    certificate); it is proved when that bound meets its set, and when the gap left is wider than
    ``_HIGHS_MAX_GAP_IMAGES`` and ``_HIGHS_MAX_GAP_SHARE`` of the set (with a time limit), it gets
    :func:`decomposition_bound` instead of HiGHS (:func:`_bound_big_component`) and is left,
    unproved, to the caller's search in windows; where the process has two cores, that search
    already runs beside the bound work, until ``time_share`` of the component's time has passed
    (the rest is for a connection that may follow), and starts with the search on the whole
    component that the caller then leaves to it (``warm_start`` is greedy's there, see
    :func:`_cut_components`). Components are solved smallest first; each
    gets a share of the remaining time in proportion to its size. The components whose solve
    used up its share unproved are solved again, from their best set, in the time the others
    left (shared the same way), until none is left or the call's time is. Returns ``(mask (n,),
    lower bound per component, stopped at the time limit)``: the last is true only when a
    component is unproved because the time ran out, not, say,
    at HiGHS's ``mip_gap``.
    """
    chosen = forced.copy()
    bounds = np.zeros(graph.num_components, dtype=np.int64)
    active = residual > 0
    components = graph.component_vertices()
    order = np.argsort([c.size for c in components], kind="stable")
    left = float(sum(c.size for c in components))
    timed_out: list[_ComponentMilp] = []
    left_to_search = False
    bounded_first = _cut_components(graph, forced, residual)
    for c in order.tolist():
        vertices = components[c]
        forced_here = int(np.count_nonzero(forced[vertices]))
        rows = vertices[active[vertices]]
        left -= vertices.size
        if rows.size == 0:
            bounds[c] = forced_here
            continue
        sub_rows = graph.adjacency[rows]
        columns = np.unique(sub_rows.indices)
        columns = columns[~forced[columns]]
        matrix = sub_rows[:, columns]
        chosen[vertices] |= warm_start[vertices]
        bounds[c] = forced_here
        milp = _ComponentMilp(
            c, vertices, forced[vertices], columns, matrix, residual[rows].astype(np.float64)
        )
        if clock.out_of_time():
            timed_out.append(milp)
            continue
        remaining = clock.remaining()
        share = None if remaining is None else remaining * vertices.size / (vertices.size + left)
        if bounded_first[c]:
            needs_highs, share = _bound_big_component(
                graph,
                cover_number,
                milp,
                rows,
                residual,
                chosen,
                bounds,
                share=share,
                share_of_remaining=vertices.size / (vertices.size + left),
                clock=clock,
                time_share=time_share,
            )
            if not needs_highs:
                left_to_search = left_to_search or (np.count_nonzero(chosen[vertices]) > bounds[c])
                continue
        if not milp.solve(chosen, bounds, share, clock=clock, mip_gap=mip_gap):
            timed_out.append(milp)
    while timed_out and not clock.out_of_time():
        remaining = clock.remaining()
        if remaining is not None and remaining < _RETRY_MIN_S:
            break
        left = float(sum(milp.vertices.size for milp in timed_out))
        retry, timed_out = timed_out, []
        for milp in retry:
            size = milp.vertices.size
            left -= size
            remaining = clock.remaining()
            share = None if remaining is None else remaining * size / (size + left)
            if not milp.solve(chosen, bounds, share, clock=clock, mip_gap=mip_gap):
                timed_out.append(milp)
    return chosen, bounds, bool(timed_out) or left_to_search


def _cut_components(graph: _LocalGraph, forced: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """Per component: whether :func:`ilp_dominating_set` bounds it with cuts first, as it has at
    least ``_CUTTING_PLANE_MIN_COLUMNS`` free columns (unforced vertices next to a row with
    ``residual`` demand)."""
    free_columns = (graph.adjacency @ (residual > 0).astype(np.float64) > 0) & ~forced
    return graph.count_per_component(free_columns) >= _CUTTING_PLANE_MIN_COLUMNS


def _bound_big_component(
    graph: _LocalGraph,
    cover_number: int,
    milp: _ComponentMilp,
    rows: np.ndarray,
    residual: np.ndarray,
    chosen: np.ndarray,
    bounds: np.ndarray,
    *,
    share: float | None,
    share_of_remaining: float,
    clock: _Clock,
    time_share: float,
) -> tuple[bool, float | None]:
    """The bound work of a component with many free columns, for :func:`ilp_dominating_set`.

    :func:`cutting_plane_bound` first (its cuts join ``milp``); where the gap it leaves is wider
    than HiGHS closes in the time, :func:`decomposition_bound` instead of HiGHS. With a second
    core, :class:`_WindowSearchThread` searches the component meanwhile, until ``time_share``
    of its ``share`` (seconds) has passed, and the decomposition gets the rest of that time.
    Raises ``bounds[milp.component]`` and keeps the smaller set in ``chosen``. Returns whether
    HiGHS is to solve the component next and its share of the time left then (``share`` is
    recomputed as ``share_of_remaining`` of it).
    """
    c, vertices = milp.component, milp.vertices
    forced_here = int(np.count_nonzero(milp.forced))
    # The incumbent is the local search's; HiGHS's sub-MIP heuristics (RINS, RENS) ran for
    # seconds without reaching its interrupt checks, the likely cause of a 60 s call that took
    # 81 s on a city graph (k = 2), and never improved the incumbent.
    milp.highs_options = {"mip_heuristic_run_rins": False, "mip_heuristic_run_rens": False}
    outside = graph.component != c
    fixed = outside.copy()
    fixed[vertices[milp.forced]] = True
    search_beside = (
        _WindowSearchThread(
            graph,
            cover_number,
            # Feasible: the components not solved yet are empty in ``chosen``, but fixed and
            # out of this one's reach, so any cover of theirs will do.
            chosen | outside,
            fixed=fixed,
            deadline=time.perf_counter() + time_share * share,
            should_stop=clock.should_stop_now,
        )
        if share is not None and _THREADS > 1
        else contextlib.nullcontext()
    )
    with search_beside as search:
        certificate = cutting_plane_bound(
            graph,
            rows,
            milp.columns,
            residual,
            time_limit=None if share is None else _CUTTING_PLANE_TIME_SHARE * share,
            # With the search beside, the time after the cuts is the regions': a round that
            # gains more than they would may take it.
            late_time_limit=None
            if search is None
            else _CUTTING_PLANE_LATE_TIME_SHARE * time_share * share,
            should_stop=clock.should_stop,
        )
        bounds[c] = forced_here + _ceil_bound(certificate.bound)
        milp.model = sp.vstack([milp.model, certificate.cuts], format="csr")
        milp.demand = np.concatenate([milp.demand, certificate.rhs])
        remaining = clock.remaining()
        if remaining is not None:
            share = remaining * share_of_remaining
        if search is not None:
            # What follows is decided on the set the search before the ILP would have left.
            chosen[vertices] = search.component_searched()[vertices]
        size = int(np.count_nonzero(chosen[vertices]))
        if size <= bounds[c]:
            return False, share
        if share is None or size - bounds[c] <= max(
            _HIGHS_MAX_GAP_IMAGES, _HIGHS_MAX_GAP_SHARE * size
        ):
            if search is not None:
                chosen[vertices] = search.finish(stop=True)[vertices]
            return True, share
        # A gap HiGHS does not close in the time: the regions' integrality raises the bound
        # instead, and the search (beside it, or after the ILP) gets the rest.
        if search is None:
            region_time = _DECOMPOSITION_TIME_SHARE * share
        else:
            region_time = max(search.deadline - time.perf_counter(), 0.0)
        bound = decomposition_bound(
            graph,
            rows,
            milp.columns,
            certificate,
            residual[rows].astype(np.float64),
            time_limit=region_time,
            should_stop=clock.should_stop,
            deadline=clock.solver_deadline(),
        )
        bounds[c] = max(bounds[c], forced_here + _ceil_bound(bound))
        if search is not None:
            chosen[vertices] = search.finish(stop=False)[vertices]
        return False, share


class _WindowSearchThread:
    """The search of one component from ``start`` with ``fixed`` vertices fixed, on a thread of
    its own until ``deadline`` (a ``time.perf_counter()``), ``should_stop()`` or
    :meth:`finish` with ``stop``: :func:`local_search_dominating_set` for
    ``_SEARCH_TIME_SHARE`` of its time (what :func:`select_keyframes` gives the rest of the
    graph before the ILP), then :func:`search_in_windows`. Its kernel releases the GIL
    (``nogil``), as HiGHS does, so it has a core to itself while the bound work runs on the
    other."""

    def __init__(
        self,
        graph: _LocalGraph,
        cover_number: int,
        start: np.ndarray,
        *,
        fixed: np.ndarray,
        deadline: float,
        should_stop: Callable[[], bool],
    ):
        self.deadline = deadline
        self._stop = threading.Event()
        self._result = start.copy()  # the search copies it again: this one stays the start
        self._error: BaseException | None = None
        self._component_searched = threading.Event()

        def stopped() -> bool:
            return self._stop.is_set() or should_stop()

        def run() -> None:
            try:
                searched = local_search_dominating_set(
                    graph.indptr,
                    graph.indices,
                    cover_number,
                    self._result,
                    fixed=fixed,
                    time_budget=_SEARCH_TIME_SHARE * max(deadline - time.perf_counter(), 0.0),
                    should_stop=stopped,
                )
                self._result = searched
                self._component_searched.set()
                self._result = search_in_windows(
                    graph.indptr,
                    graph.indices,
                    cover_number,
                    searched,
                    fixed=fixed,
                    time_budget=max(deadline - time.perf_counter(), 0.0),
                    should_stop=stopped,
                )
            except BaseException as error:  # re-raised by finish(), in the caller's thread
                self._error = error
            finally:
                self._component_searched.set()

        self._thread = threading.Thread(target=run, name="slimloc-window-search", daemon=True)
        self._thread.start()

    def __enter__(self) -> _WindowSearchThread:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._stop.set()
        self._thread.join()

    def component_searched(self) -> np.ndarray:
        """The set (mask ``(n,)``) that the search on the whole component left before the
        windows, or the windows' if they have ended; waits for the first (at most
        ``_SEARCH_TIME_SHARE`` of the thread's time)."""
        self._component_searched.wait()
        if self._error is not None:
            raise self._error
        return self._result

    def finish(self, *, stop: bool) -> np.ndarray:
        """The smallest set found (mask ``(n,)``, never larger than ``start``), after stopping
        the search now (``stop``) or letting it run to its deadline."""
        if stop:
            self._stop.set()
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._result


# Time left below which the components that ran out of their share are not solved again.
_RETRY_MIN_S = 0.05


@dataclass
class _ComponentMilp:
    """Eq. (2) of one component over its free ``columns``: ``model @ x >= demand`` (the rows
    with demand left, plus the cutting planes' cuts for a big component)."""

    component: int
    vertices: np.ndarray  # (s,) the component's vertices
    forced: np.ndarray  # (s,) bool: forced (in every solution, not in the model)
    columns: np.ndarray  # (c,) the free vertices of the rows
    model: sp.csr_matrix
    demand: np.ndarray
    highs_options: dict[str, object] = field(default_factory=dict)

    def solve(
        self,
        chosen: np.ndarray,
        bounds: np.ndarray,
        share: float | None,
        *,
        clock: _Clock,
        mip_gap: float,
    ) -> bool:
        """Solve from the component's set in ``chosen`` for ``share`` seconds; keep HiGHS's set
        in ``chosen`` when no larger and raise ``bounds``. False when the solve stopped
        unproved having used its share, i.e. when more time could help."""
        start = chosen[self.columns]
        started = time.perf_counter()
        solution = solve_milp(
            np.ones(self.columns.size),
            self.model,
            self.demand,
            integer=True,
            time_limit=share,
            mip_gap=mip_gap,
            warm_start=start.astype(np.float64),
            should_stop=clock.should_stop,
            deadline=clock.solver_deadline(),
            highs_options=self.highs_options,
        )
        if solution.x is not None and np.count_nonzero(solution.x > 0.5) <= np.count_nonzero(start):
            chosen[self.vertices] = self.forced
            chosen[self.columns] = solution.x > 0.5
        bound = int(np.count_nonzero(self.forced)) + _ceil_bound(solution.lower_bound)
        bounds[self.component] = max(bounds[self.component], bound)
        if solution.optimal or share is None:
            return True
        # A solve that ended well before its share (HiGHS gave up) gains nothing from more.
        return time.perf_counter() - started < _RETRY_USED_SHARE * share


# A solve that stopped unproved after this share of its time ran out of it.
_RETRY_USED_SHARE = 0.9


def lp_dual_bound(
    matrix: sp.csr_matrix,
    demand: np.ndarray,
    *,
    time_limit: float | None,
    should_stop: ShouldStop = None,
) -> float:
    """A proven lower bound on ``min 1^T x, matrix @ x >= demand, x in [0, 1]^n`` from LP duals.

    For any ``y >= 0`` the Lagrangian ``L(y) = demand^T y + sum_j min(0, 1 - (matrix^T y)_j)``
    is a lower bound (weak duality with the box ``0 <= x <= 1``), so HiGHS's interior-point
    duals (no crossover) need not be exact or even feasible: the bound is evaluated here from
    them, not taken from the solver. ``-inf`` when the solver returns no duals in time.
    """
    return _interior_point_lp(matrix, demand, time_limit=time_limit, should_stop=should_stop)[0]


def _interior_point_lp(
    matrix: sp.csr_matrix,
    demand: np.ndarray,
    *,
    time_limit: float | None,
    should_stop: ShouldStop = None,
    deadline: float | None = None,
) -> tuple[float, np.ndarray | None, np.ndarray | None]:
    """``(weak-duality bound, x (n,), y (m,))`` of the LP of :func:`lp_dual_bound`; ``(-inf,
    None, None)`` when HiGHS returns no duals in time."""
    solution = solve_milp(
        np.ones(matrix.shape[1]),
        matrix,
        demand,
        integer=False,
        solver="ipm",
        time_limit=time_limit,
        should_stop=should_stop,
        deadline=deadline,
    )
    if (
        solution.x is None
        or solution.row_dual is None
        or not np.all(np.isfinite(solution.row_dual))
    ):
        return -math.inf, None, None
    dual = np.maximum(solution.row_dual, 0.0)
    reduced = 1.0 - matrix.T @ dual
    bound = float(demand @ dual + np.minimum(reduced, 0.0).sum())
    return bound, np.clip(solution.x, 0.0, 1.0), dual


@dataclass
class CuttingPlaneBound:
    """What :func:`cutting_plane_bound` proved: ``bound`` (``-inf`` if nothing) and the cuts
    binding at the LP that proved it, ``cuts @ x >= rhs`` (``(c, columns)``, ``(c,)``), valid
    for every integer solution, so they can go to the MILP too. ``row_dual`` (``(m,)``, one per
    row of the rows passed) and ``cut_dual`` (``(c,)``) are that LP's duals (``>= 0``; their
    weak-duality value is ``bound``), ``cut_sets`` (``(c, n)``, 0/1) the rows each cut was
    rounded from (a cut is valid for every set satisfying those rows alone)."""

    bound: float
    cuts: sp.csr_matrix
    rhs: np.ndarray
    rounds: int
    row_dual: np.ndarray | None = None
    cut_dual: np.ndarray | None = None
    cut_sets: sp.csr_matrix | None = None


def neighbourhood_cut_rows(
    graph: _LocalGraph,
    x: np.ndarray,
    residual: np.ndarray,
    free: np.ndarray,
) -> tuple[list[bytes], sp.csr_matrix, np.ndarray, sp.csr_matrix]:
    """The Chvatal-Gomory cuts of :func:`keyframe_kernels.neighbourhood_cuts` violated by ``x``.

    ``x`` (``(n,)``, 0 on columns that are not ``free``) is a fractional solution of the rows
    ``sum_{j in N(r), free} x_j >= residual[r]``. Returns one key per cut (its content, to skip
    duplicates), the cuts as ``(c, n)`` CSR over vertex indices, their right sides ``(c,)``
    and the rows each was rounded from, ``(c, n)`` 0/1 CSR.
    """
    x = np.ascontiguousarray(np.where(free, x, 0.0), dtype=np.float64)
    set_start, set_rows, cut_start, cut_columns, cut_coef, cut_rhs = (
        keyframe_kernels.neighbourhood_cuts(
            graph.indptr,
            graph.indices,
            x,
            np.ascontiguousarray(residual, dtype=np.int64),
            np.ascontiguousarray(free, dtype=np.bool_),
            _CUT_MAX_ROWS,
            _CUT_BRANCHES,
        )
    )
    sets = sp.csr_matrix(
        (np.ones(set_rows.size), set_rows, set_start), shape=(cut_rhs.size, graph.n)
    )
    keys = [
        cut_columns[a:b].tobytes() + cut_coef[a:b].tobytes() + bytes(str(rhs), "ascii")
        for a, b, rhs in zip(cut_start[:-1], cut_start[1:], cut_rhs.tolist(), strict=True)
    ]
    cuts = sp.csr_matrix(
        (cut_coef.astype(np.float64), cut_columns, cut_start), shape=(len(keys), graph.n)
    )
    return keys, cuts, cut_rhs.astype(np.float64), sets


def half_cut_rows(
    model: sp.csr_matrix,
    rhs: np.ndarray,
    x: np.ndarray,
    row_sets: sp.csr_matrix,
    columns: np.ndarray,
) -> tuple[list[bytes], sp.csr_matrix, np.ndarray, sp.csr_matrix]:
    """The {0, 1/2}-Chvatal-Gomory cuts of the LP rows ``model @ x >= rhs`` violated by ``x``.

    ``model`` (``(m, c)``, non-negative integers, over the free ``columns``) holds the rows of
    Eq. (2) and the cuts found so far, so the cuts here are of rank 2 and more. For a set ``S``
    of its rows (:func:`keyframe_kernels.half_cut_sets`), ``a = sum_S model_r``, ``b = sum_S
    rhs_r`` and ``K`` the columns with ``x > 1/2``, substituting ``x_j = 1 - xbar_j`` on ``K``
    and halving gives ``sum_{j not in K} a_j/2 x_j - sum_{j in K} a_j/2 xbar_j >= (b - a(K))/2``;
    with every column ``>= 0`` its coefficients round up, and then its right side:

        ``sum_{j not in K} ceil(a_j / 2) x_j + sum_{j in K} floor(a_j / 2) x_j
        >= ceil((b - a(K)) / 2) + sum_{j in K} floor(a_j / 2)``,

    valid for every 0/1 solution of the rows of ``S`` (Caprara and Fischetti, 1996). It is cut
    off by ``(1 - slack(S) - sum_{j odd} min(x_j, 1 - x_j)) / 2`` when ``b - a(K)`` is odd.
    ``row_sets`` (``(m, n)``, 0/1) are the rows of Eq. (2) that each row comes from (itself, or
    a cut's); a cut's are the union over ``S``. Returns one key per cut (its content in vertex
    indices), the cuts as ``(c', c)`` CSR, their right sides and their rows ``(c', n)``.
    """
    m = model.shape[0]
    coefficient = np.rint(model.data).astype(np.int64)
    integral_rhs = np.rint(rhs).astype(np.int64)
    complemented = x > 0.5
    weight = np.minimum(x, 1.0 - x)
    weight = np.where(weight > _HALF_CUT_INTEGRAL, weight, 0.0)
    slack = np.maximum(model @ x - rhs, 0.0)
    entry_row = np.repeat(np.arange(m), np.diff(model.indptr))
    complemented_sum = np.bincount(
        entry_row, weights=coefficient * complemented[model.indices], minlength=m
    )
    parity = (integral_rhs - np.rint(complemented_sum).astype(np.int64)) % 2
    candidates = np.flatnonzero(slack < 1.0 - 1e-6)
    position = np.full(m, -1, dtype=np.int64)
    position[candidates] = np.arange(candidates.size)
    odd_entry = (coefficient % 2 == 1) & (weight[model.indices] > 0) & (position[entry_row] >= 0)
    odd = sp.csr_matrix(
        (
            np.ones(int(np.count_nonzero(odd_entry))),
            (position[entry_row[odd_entry]], model.indices[odd_entry]),
        ),
        shape=(candidates.size, model.shape[1]),
    )
    by_column = odd.tocsc()
    set_start, set_rows = keyframe_kernels.half_cut_sets(
        odd.indptr.astype(np.int64),
        odd.indices.astype(np.int64),
        by_column.indptr.astype(np.int64),
        by_column.indices.astype(np.int64),
        np.ascontiguousarray(weight),
        np.ascontiguousarray(slack[candidates]),
        np.ascontiguousarray(parity[candidates]),
        _HALF_CUT_MAX_ROWS,
        _HALF_CUT_BRANCHES,
    )
    empty = sp.csr_matrix((0, model.shape[1]))
    if set_start.size <= 1:
        return [], empty, np.zeros(0), sp.csr_matrix((0, row_sets.shape[1]))
    unique_sets: dict[bytes, int] = {}
    for i, (a, b) in enumerate(zip(set_start[:-1], set_start[1:], strict=True)):
        unique_sets.setdefault(set_rows[a:b].tobytes(), i)
    chosen = np.array(list(unique_sets.values()), dtype=np.int64)
    lengths = set_start[chosen + 1] - set_start[chosen]
    members = np.concatenate([set_rows[set_start[i] : set_start[i + 1]] for i in chosen])
    indicator = sp.csr_matrix(
        (np.ones(members.size), (np.repeat(np.arange(chosen.size), lengths), candidates[members])),
        shape=(chosen.size, m),
    )
    integral_model = sp.csr_matrix((coefficient, model.indices, model.indptr), shape=model.shape)
    sums = (indicator.astype(np.int64) @ integral_model).tocsr()
    sums.sort_indices()
    total_rhs = indicator.astype(np.int64) @ integral_rhs
    on_complemented = complemented[sums.indices]
    halved = np.where(on_complemented, sums.data // 2, (sums.data + 1) // 2)
    sum_row = np.repeat(np.arange(chosen.size), np.diff(sums.indptr))
    complemented_total = np.bincount(
        sum_row, weights=sums.data * on_complemented, minlength=chosen.size
    )
    complemented_half = np.bincount(
        sum_row, weights=halved * on_complemented, minlength=chosen.size
    )
    cut_rhs = (total_rhs - np.rint(complemented_total).astype(np.int64) + 1) // 2 + np.rint(
        complemented_half
    ).astype(np.int64)
    cuts = sp.csr_matrix((halved.astype(np.float64), sums.indices, sums.indptr), shape=sums.shape)
    cuts.eliminate_zeros()
    violation = cut_rhs - cuts @ x
    violated = np.flatnonzero(violation > _HALF_CUT_MIN_VIOLATION)
    # The most violated first, at most _HALF_CUT_MAX_PER_ROUND: the LP's time grows with rows.
    violated = violated[np.argsort(-violation[violated], kind="stable")][:_HALF_CUT_MAX_PER_ROUND]
    violated.sort()
    cuts, cut_rhs = cuts[violated], cut_rhs[violated]
    sets = (indicator[violated] @ row_sets).tocsr()
    sets.data[:] = 1.0
    keys = [
        columns[cuts.indices[a:b]].tobytes()
        + cuts.data[a:b].astype(np.int64).tobytes()
        + bytes(str(value), "ascii")
        for a, b, value in zip(cuts.indptr[:-1], cuts.indptr[1:], cut_rhs.tolist(), strict=True)
    ]
    return keys, cuts, cut_rhs.astype(np.float64), sets


def cutting_plane_bound(
    graph: _LocalGraph,
    rows: np.ndarray,
    columns: np.ndarray,
    residual: np.ndarray,
    *,
    time_limit: float | None,
    late_time_limit: float | None = None,
    should_stop: ShouldStop = None,
    max_rounds: int | None = None,
) -> CuttingPlaneBound:
    """A lower bound on Eq. (2) restricted to ``rows`` and the free ``columns`` (sorted) by LP,
    Chvatal-Gomory cuts on neighbourhoods, {0, 1/2}-cuts of the LP's rows and LP again.

    Each round solves the LP relaxation of the rows (demand ``residual[rows]``) plus the cuts
    found so far with the interior-point method, takes the weak-duality bound of its duals
    (:func:`lp_dual_bound`: valid for the integer program because every cut is, however
    inexact the duals), drops the cuts whose dual is at most ``_CUT_MIN_DUAL`` and adds those
    of :func:`neighbourhood_cut_rows` and :func:`half_cut_rows` (on that LP's rows, cuts
    included) that the LP solution violates. Stops when no cut is violated,
    when a round gains less than ``_CUTTING_PLANE_MIN_GAIN``, when the next LP would not fit in
    ``time_limit`` (its time grows with its rows) or after ``max_rounds`` LPs. A round that
    would not fit still runs when it would fit in ``late_time_limit`` and the round before
    raised the bound by at least ``_CUTTING_PLANE_LATE_MIN_GAIN``.
    """
    started = time.perf_counter()
    deadline = math.inf if time_limit is None else started + time_limit
    late_deadline = (
        deadline if late_time_limit is None else max(deadline, started + late_time_limit)
    )
    demand = residual[rows].astype(np.float64)
    matrix = graph.adjacency[rows][:, columns]
    row_residual = np.zeros(graph.n, dtype=np.int64)
    row_residual[rows] = residual[rows]
    free = np.zeros(graph.n, dtype=bool)
    free[columns] = True
    position = np.full(graph.n, -1, dtype=np.int64)
    position[columns] = np.arange(columns.size)
    cuts = sp.csr_matrix((0, columns.size))
    rhs = np.zeros(0)
    sets = sp.csr_matrix((0, graph.n))
    # The rows of Eq. (2) each LP row comes from: a row of the graph, itself.
    row_sets = sp.csr_matrix(
        (np.ones(rows.size), rows, np.arange(rows.size + 1)), shape=(rows.size, graph.n)
    )
    keys: list[bytes] = []
    best = CuttingPlaneBound(-math.inf, cuts, rhs, 0)
    rounds = 0
    last_seconds = 0.0
    last_rows = 1
    last_gain = math.inf
    separation_seconds = 0.0

    def next_round_fits(model_rows: int, before: float) -> bool:
        # The next LP's time grows with its rows (as the 1.5th power), after ``before`` seconds.
        end = time.perf_counter() + before + last_seconds * (model_rows / last_rows) ** 1.5
        return end <= deadline or (
            end <= late_deadline and last_gain >= _CUTTING_PLANE_LATE_MIN_GAIN
        )

    while max_rounds is None or rounds < max_rounds:
        now = time.perf_counter()
        model_rows = matrix.shape[0] + cuts.shape[0]
        if rounds and not next_round_fits(model_rows, 0.0):
            break
        model = sp.vstack([matrix, cuts], format="csr")
        bound, x, dual = _interior_point_lp(
            model,
            np.concatenate([demand, rhs]),
            time_limit=None if time_limit is None else max(late_deadline - now, 0.0),
            should_stop=should_stop,
            deadline=None if time_limit is None else late_deadline,
        )
        rounds += 1
        last_seconds, last_rows = time.perf_counter() - now, model_rows
        if x is None or dual is None:
            break
        lp_rhs, lp_sets = np.concatenate([demand, rhs]), sp.vstack([row_sets, sets], format="csr")
        binding = np.flatnonzero(dual[matrix.shape[0] :] > _CUT_MIN_DUAL)
        cuts, rhs, keys = cuts[binding], rhs[binding], [keys[i] for i in binding]
        sets = sets[binding]
        gain = last_gain = bound - best.bound
        if bound > best.bound:
            cut_dual = dual[matrix.shape[0] :][binding]
            best = CuttingPlaneBound(
                bound, cuts, rhs, rounds, dual[: matrix.shape[0]], cut_dual, sets
            )
        if gain < _CUTTING_PLANE_MIN_GAIN or (should_stop is not None and should_stop()):
            break
        # Separating takes seconds too (the {0, 1/2}-cuts up to 2 s a round on 3k images), so
        # none when the next LP would not fit even with only the cuts kept: its cuts would go
        # unused and the call past its time limit.
        if not next_round_fits(matrix.shape[0] + cuts.shape[0], separation_seconds):
            break
        separation_started = time.perf_counter()
        x_vertex = np.zeros(graph.n)
        x_vertex[columns] = x
        new_keys, new_cuts, new_rhs, new_sets = neighbourhood_cut_rows(
            graph, x_vertex, row_residual, free
        )
        new_cuts = sp.csr_matrix(
            (new_cuts.data, position[new_cuts.indices], new_cuts.indptr),
            shape=(len(new_keys), columns.size),
        )
        half_keys, half_cuts, half_rhs, half_sets = half_cut_rows(
            model, lp_rhs, x, lp_sets, columns
        )
        new_keys += half_keys
        new_cuts = sp.vstack([new_cuts, half_cuts], format="csr")
        new_rhs = np.concatenate([new_rhs, half_rhs])
        new_sets = sp.vstack([new_sets, half_sets], format="csr")
        seen = set(keys)
        fresh = []
        for i, key in enumerate(new_keys):
            if key not in seen:
                seen.add(key)
                fresh.append(i)
        separation_seconds = time.perf_counter() - separation_started
        if not fresh:
            break
        added = new_cuts[fresh]
        cuts = sp.vstack([cuts, added], format="csr")
        rhs = np.concatenate([rhs, new_rhs[fresh]])
        sets = sp.vstack([sets, new_sets[fresh]], format="csr")
        keys += [new_keys[i] for i in fresh]
    best.rounds = rounds
    return best


# The regions of the decomposition bound: breadth-first micro-regions of about this many
# vertices, merged where cuts with dual weight span them into regions of at most this many
# rows (city seed 2, k = 2: 47 regions, bound 499.46 -> 501.32 in 22 s at 1 s each; regions of
# 200 rows gave 500.83, of 100 rows 499.78, as more cuts span them).
_MICRO_REGION_VERTICES = 100
_REGION_MAX_ROWS = 400
# HiGHS's MIP dual bound of a region is trusted to this relative tolerance (its LPs are
# solved to tolerances of 1e-7; the regions' bounds are summed).
_REGION_BOUND_TOLERANCE = 1e-6


def decomposition_bound(
    graph: _LocalGraph,
    rows: np.ndarray,
    columns: np.ndarray,
    certificate: CuttingPlaneBound,
    demand: np.ndarray,
    *,
    time_limit: float | None,
    should_stop: ShouldStop = None,
    deadline: float | None = None,
    region_max_rows: int = _REGION_MAX_ROWS,
    workers: int = 1,
) -> float:
    """A lower bound on Eq. (2) over ``rows`` (demands ``demand``) and the free ``columns`` that
    adds the integrality of regions of the graph to the LP bound of :func:`cutting_plane_bound`:
    Lagrangian decomposition by cost splitting (Guignard and Kim, Math. Prog. 1987), the split
    read off the LP duals.

    The rows are grouped into regions (breadth-first micro-regions, merged while the dual
    weight of the cuts spanning two of them is largest and the region stays within
    ``region_max_rows`` rows). A region's model is its rows and the cuts rounded from its rows
    alone (``certificate.cut_sets``), which every set satisfying those rows satisfies; a cut
    whose rows span regions is dualized with its LP dual ``u`` (Lagrangian relaxation: ``u *
    rhs`` joins the bound and ``u * cut`` leaves the column costs). Each column's remaining
    cost ``1 - sum u * cut_j`` is split among the regions in proportion to the dual weight
    ``y^T A_j`` of their rows and cuts (the rest, its reduced cost, to the region of largest
    weight), so for every 0/1 ``x`` the regions' costs sum to ``1^T x`` less the dualized
    part: the dualized constant plus the sum of each region's minimum cost is a lower bound.
    Each region's minimum is bounded below by HiGHS's MIP dual bound (``time_limit`` shared
    in proportion to its rows, ``workers`` regions solved at once) and by weak duality with
    its rows' and cuts' duals, which alone sum to the LP bound again; the regions'
    integrality is what is gained. The ILP uses one worker (its search in windows has the other
    core); ``bench/keyframes.py --region-threads`` compares more.
    """
    started = time.perf_counter()
    n = graph.n
    row_dual = certificate.row_dual
    cut_dual = certificate.cut_dual
    cut_sets = certificate.cut_sets
    if row_dual is None or cut_dual is None or cut_sets is None:
        return certificate.bound
    matrix = graph.adjacency[rows][:, columns].tocsr()
    cuts, rhs = certificate.cuts.tocsr(), certificate.rhs
    row_dual = np.maximum(row_dual, 0.0)
    cut_dual = np.maximum(cut_dual, 0.0)
    region = _region_of_rows(graph, rows, cut_sets, cut_dual * rhs, region_max_rows)
    num_regions = int(region.max()) + 1 if region.size else 0
    row_region = np.full(n, -1, dtype=np.int64)
    row_region[rows] = region
    # A cut belongs to a region when all its rows do; -1: it spans regions and is dualized.
    set_rows = cut_sets.indices
    owner = np.repeat(np.arange(cuts.shape[0]), np.diff(cut_sets.indptr))
    low = np.full(cuts.shape[0], np.iinfo(np.int64).max)
    high = np.full(cuts.shape[0], -1)
    np.minimum.at(low, owner, row_region[set_rows])
    np.maximum.at(high, owner, row_region[set_rows])
    cut_region = np.where(low == high, high, -1)
    spanning = cut_region < 0
    constant = float(cut_dual[spanning] @ rhs[spanning])
    cost_left = 1.0 - cuts[spanning].T @ cut_dual[spanning]
    # Dual weight of each region on each column: (regions, columns).
    kept = np.flatnonzero(~spanning)
    weight_rows = sp.csr_matrix(
        (row_dual, (region, np.arange(rows.size))), shape=(num_regions, rows.size)
    )
    weight_cuts = sp.csr_matrix(
        (cut_dual[kept], (cut_region[kept], kept)), shape=(num_regions, cuts.shape[0])
    )
    weight = (weight_rows @ matrix + weight_cuts @ cuts).tocsc()
    total = np.asarray(weight.sum(axis=0)).ravel()
    scale = np.where(
        total > np.maximum(cost_left, 0.0),
        np.maximum(cost_left, 0.0) / np.maximum(total, 1e-300),
        1.0,
    )
    # The rest of a column's cost goes to a region whose model holds it: that of largest
    # weight, or, with no weight anywhere, that of its first row. A column in no row is in no
    # region's model: it adds min(0, cost) (none such in the ILP's components).
    by_column = matrix.tocsc()
    in_a_row = np.diff(by_column.indptr) > 0
    first_row = by_column.indices[np.minimum(by_column.indptr[:-1], max(by_column.nnz - 1, 0))]
    home = np.where(
        total > 0,
        np.asarray(weight.argmax(axis=0)).ravel(),
        np.where(in_a_row, region[first_row] if region.size else 0, 0),
    )
    rest = np.where(in_a_row, cost_left - total * scale, 0.0)
    constant += float(np.minimum(cost_left[~in_a_row], 0.0).sum())
    cost = (
        weight @ sp.diags(scale)
        + sp.csr_matrix((rest, (home, np.arange(columns.size))), shape=weight.shape)
    ).tocsr()
    region_rows = np.argsort(region, kind="stable")
    row_bounds = np.searchsorted(region[region_rows], np.arange(num_regions + 1))
    region_cuts = np.argsort(cut_region, kind="stable")
    cut_bounds = np.searchsorted(cut_region[region_cuts], np.arange(num_regions + 1))
    problems = []
    for r in range(num_regions):
        these_rows = region_rows[row_bounds[r] : row_bounds[r + 1]]
        these_cuts = region_cuts[cut_bounds[r] : cut_bounds[r + 1]]
        model = sp.vstack([matrix[these_rows], cuts[these_cuts]], format="csr")
        present = np.unique(model.indices)
        model = model[:, present]
        region_demand = np.concatenate([demand[these_rows], rhs[these_cuts]])
        region_cost = np.asarray(cost[r, present].todense()).ravel()
        duals = np.concatenate([row_dual[these_rows], cut_dual[these_cuts]])
        reduced = region_cost - model.T @ duals
        dual_bound = float(region_demand @ duals + np.minimum(reduced, 0.0).sum())
        problems.append(
            _RegionProblem(region_cost, model, region_demand, dual_bound, these_rows.size)
        )
    region_deadline = None if time_limit is None else started + time_limit
    solved = _solve_regions(
        problems,
        deadline=region_deadline,
        workers=workers,
        should_stop=should_stop,
        hard_deadline=deadline,
    )
    return constant + sum(solved)


@dataclass
class _RegionProblem:
    """One region of :func:`decomposition_bound`: ``min cost @ x, model @ x >= demand``, x 0/1,
    whose minimum is at least ``dual_bound`` (weak duality with the LP's duals)."""

    cost: np.ndarray
    model: sp.csr_matrix
    demand: np.ndarray
    dual_bound: float
    rows: int


def _solve_regions(
    problems: list[_RegionProblem],
    *,
    deadline: float | None,
    workers: int,
    should_stop: ShouldStop,
    hard_deadline: float | None,
) -> list[float]:
    """A proven lower bound on each region's minimum: HiGHS's MIP dual bound where higher than
    the region's ``dual_bound``.

    ``workers`` threads solve regions at once (HiGHS releases the GIL while it runs; each
    thread's HiGHS has its own scheduler, one thread each here), each region started with a
    share of the wall-clock time left to ``deadline`` in proportion to its rows among those
    not yet started, times the workers (capped at the time left). ``hard_deadline`` is the
    call's, enforced at HiGHS's interrupt checks (:func:`solve_milp`).
    """
    lock = threading.Lock()
    rows_unstarted = float(sum(problem.rows for problem in problems))
    result = [problem.dual_bound for problem in problems]

    def solve(i: int) -> None:
        nonlocal rows_unstarted
        problem = problems[i]
        with lock:
            share = None
            if deadline is not None:
                left = deadline - time.perf_counter()
                share = min(left, left * workers * problem.rows / max(rows_unstarted, 1.0))
            rows_unstarted -= problem.rows
        if (should_stop is not None and should_stop()) or (share is not None and share <= 0.0):
            return
        solution = solve_milp(
            problem.cost,
            problem.model,
            problem.demand,
            integer=True,
            time_limit=share,
            mip_gap=1e-9,
            should_stop=should_stop,
            deadline=hard_deadline,
        )
        if math.isfinite(solution.lower_bound):
            tolerance = _REGION_BOUND_TOLERANCE * (1.0 + abs(solution.lower_bound))
            result[i] = max(result[i], solution.lower_bound - tolerance)

    if workers <= 1:
        for i in range(len(problems)):
            solve(i)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(solve, range(len(problems))))
    return result


def _region_of_rows(
    graph: _LocalGraph,
    rows: np.ndarray,
    cut_sets: sp.csr_matrix,
    cut_weight: np.ndarray,
    max_rows: int,
) -> np.ndarray:
    """Region label ``(r,)`` of each of ``rows`` for :func:`decomposition_bound`.

    Micro-regions: a multi-source breadth-first search from every ``_MICRO_REGION_VERTICES``-th
    row of a seeded random order (each vertex joins the first source to reach it; again from
    the rows left unreached, in another component, until none is left). Two
    micro-regions are joined, heaviest pair first, where the cuts whose rows lie in both
    weigh most (``cut_weight``: dual times right side), unless the region would exceed
    ``max_rows`` rows.
    """
    n = graph.n
    rng = np.random.default_rng(0)
    label = np.full(n, -1, dtype=np.int64)
    count = 0
    unreached = rng.permutation(rows)
    while unreached.size:  # once per component of the graph that ``rows`` touch
        sources = unreached[::_MICRO_REGION_VERTICES]
        label[sources] = count + np.arange(sources.size)
        count += sources.size
        frontier = sources
        while frontier.size:
            owner, around = gather_neighbours(graph.indptr, graph.indices, frontier)
            fresh = label[around] < 0
            reached, first = np.unique(around[fresh], return_index=True)
            label[reached] = label[frontier[owner[fresh][first]]]
            frontier = reached
        unreached = unreached[label[unreached] < 0]
    micro = label[rows]
    row_label = np.full(n, -1, dtype=np.int64)
    row_label[rows] = micro
    size = np.bincount(micro, minlength=count).astype(np.int64)
    pair_weight: dict[tuple[int, int], float] = {}
    for c in np.flatnonzero(cut_weight > 0).tolist():
        cut_rows = cut_sets.indices[cut_sets.indptr[c] : cut_sets.indptr[c + 1]]
        labels = np.unique(row_label[cut_rows])
        for i in range(labels.size):
            for j in range(i + 1, labels.size):
                key = (int(labels[i]), int(labels[j]))
                pair_weight[key] = pair_weight.get(key, 0.0) + float(cut_weight[c])
    parent = list(range(count))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for (a, b), _ in sorted(pair_weight.items(), key=lambda item: (-item[1], item[0])):
        root_a, root_b = find(a), find(b)
        if root_a != root_b and size[root_a] + size[root_b] <= max_rows:
            parent[root_b] = root_a
            size[root_a] += size[root_b]
    roots = np.array([find(a) for a in range(count)], dtype=np.int64)
    return np.unique(roots[micro], return_inverse=True)[1].astype(np.int64)


def bridge_ilp_connect(
    graph: _LocalGraph, in_set: np.ndarray, *, clock: _Clock, mip_gap: float
) -> np.ndarray:
    """Connect the components of a dominating set with Eq. (3) of Havlena et al.

    For every pair of set components ``(i, j)``: ``C_ij`` are the 1-vertex bridges (outside
    vertices adjacent to both) and ``C'_ij`` the 2-vertex bridges (outside edges ``(u, v)`` with
    ``u`` adjacent to ``i`` and ``v`` to ``j``). A maximum spanning tree of the component graph,
    weighted ``|C'_ij|`` when ``C_ij`` is empty and ``|C_ij| + max |C'|`` otherwise, pre-selects
    the ``m - 1`` pairs to join; Eq. (3) then picks the cheapest bridges (cost 1 or 2) that
    join every pre-selected pair. Falls back to :func:`greedy_connect` for whatever is left
    disconnected (a solver stopped at its limit). Returns added vertex indices.
    """
    indptr, indices, n = graph.indptr, graph.indices, graph.n
    chosen = np.flatnonzero(in_set)
    if chosen.size == 0:
        return np.zeros(0, dtype=np.int64)
    count, sub_labels = connected_components(induced_subgraph(graph.adjacency, chosen))
    if count <= graph.num_components:
        return np.zeros(0, dtype=np.int64)
    label = np.full(n, -1, dtype=np.int64)
    label[chosen] = sub_labels
    outside = np.flatnonzero(~in_set)
    table_owner, table_label = _label_table(indptr, indices, in_set, label, outside)
    table_vertex = outside[table_owner]
    counts = np.bincount(table_owner, minlength=outside.size)
    starts = np.cumsum(counts) - counts

    # 1-vertex bridges: every label pair within one L(v).
    one_vertex, one_a, one_b = _pairs_within_groups(table_vertex, table_label, counts[table_owner])
    # 2-vertex bridges: label pairs across an outside edge (u, v), u < v.
    owner, around = gather_neighbours(indptr, indices, outside)
    edge_u, edge_v = outside[owner], around
    keep = (~in_set[edge_v]) & (edge_u < edge_v)
    edge_u, edge_v = edge_u[keep], edge_v[keep]
    at_u = np.searchsorted(outside, edge_u)
    at_v = np.searchsorted(outside, edge_v)
    lengths = counts[at_u] * counts[at_v]
    edge = np.repeat(np.arange(edge_u.size), lengths)
    local = np.arange(edge.size) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    width = counts[at_v][edge]
    label_u = table_label[starts[at_u][edge] + local // np.maximum(width, 1)]
    label_v = table_label[starts[at_v][edge] + local % np.maximum(width, 1)]
    different = label_u != label_v
    edge, label_u, label_v = edge[different], label_u[different], label_v[different]
    two_a, two_b = np.minimum(label_u, label_v), np.maximum(label_u, label_v)
    two_key = np.unique(edge * count * count + two_a * count + two_b)
    two_edge, two_pair = two_key // (count * count), two_key % (count * count)

    one_pair = one_a * count + one_b
    pair_keys, pair_inverse = np.unique(np.concatenate([one_pair, two_pair]), return_inverse=True)
    if pair_keys.size == 0:
        return greedy_connect(indptr, indices, in_set)
    n_one = np.bincount(pair_inverse[: one_pair.size], minlength=pair_keys.size)
    n_two = np.bincount(pair_inverse[one_pair.size :], minlength=pair_keys.size)
    largest_two = int(n_two.max()) if n_two.size else 0
    weight = np.where(n_one == 0, n_two, n_one + largest_two).astype(np.float64)
    # Maximum spanning tree = minimum spanning tree of (max + 1 - w) > 0 (same edge order).
    flipped = weight.max() + 1.0 - weight
    component_graph = sp.csr_matrix(
        (flipped, (pair_keys // count, pair_keys % count)), shape=(count, count)
    )
    tree = sp.coo_matrix(minimum_spanning_tree(component_graph))
    tree_keys = np.unique(np.minimum(tree.row, tree.col) * count + np.maximum(tree.row, tree.col))

    one_in_tree = np.isin(one_pair, tree_keys)
    two_in_tree = np.isin(two_pair, tree_keys)
    one_columns, one_col_index = np.unique(one_vertex[one_in_tree], return_inverse=True)
    two_columns, two_col_index = np.unique(two_edge[two_in_tree], return_inverse=True)
    row_of_one = np.searchsorted(tree_keys, one_pair[one_in_tree])
    row_of_two = np.searchsorted(tree_keys, two_pair[two_in_tree])
    n_columns = one_columns.size + two_columns.size
    matrix = sp.csr_matrix(
        (
            np.ones(row_of_one.size + row_of_two.size),
            (
                np.concatenate([row_of_one, row_of_two]),
                np.concatenate([one_col_index, one_columns.size + two_col_index]),
            ),
        ),
        shape=(tree_keys.size, n_columns),
    )
    matrix.data[:] = 1.0  # a bridge listed twice for one pair is still one cover
    cost = np.concatenate([np.ones(one_columns.size), np.full(two_columns.size, 2.0)])
    added = np.zeros(n, dtype=bool)
    if not clock.out_of_time():
        solution = solve_milp(
            cost,
            matrix,
            np.ones(tree_keys.size),
            integer=True,
            time_limit=clock.remaining(),
            mip_gap=mip_gap,
            should_stop=clock.should_stop,
            deadline=clock.solver_deadline(),
        )
        if solution.x is not None:
            pick = solution.x > 0.5
            added[one_columns[pick[: one_columns.size]]] = True
            picked_edges = two_columns[pick[one_columns.size :]]
            added[edge_u[picked_edges]] = True
            added[edge_v[picked_edges]] = True
    combined = in_set | added
    rest = greedy_connect(indptr, indices, combined)
    added[rest] = True
    return np.flatnonzero(added)


def _pairs_within_groups(
    group: np.ndarray, values: np.ndarray, group_size: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All ``(group, values[i], values[j])`` with ``i < j`` in one group (sorted by group)."""
    index = np.arange(group.size)
    first = np.ones(group.size, dtype=bool)
    first[1:] = group[1:] != group[:-1]
    group_start = np.maximum.accumulate(np.where(first, index, 0))
    repeats = group_size - (index - group_start) - 1
    left = np.repeat(index, repeats)
    step = np.arange(left.size) - np.repeat(np.cumsum(repeats) - repeats, repeats) + 1
    right = left + step
    return group[left], values[left], values[right]


# --- exact minimum CDS (row generation with vertex-separator cuts) --------------------------


def exact_connected_dominating_set(
    graph: _LocalGraph,
    cover_number: int,
    forced: np.ndarray,
    dominating: np.ndarray,
    connected_candidates: list[np.ndarray],
    initial_bounds: np.ndarray,
    *,
    clock: _Clock,
    mip_gap: float,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Minimum CDS per component by Eq. (2) plus lazily added vertex-separator cuts.

    Any connected dominating set meets every vertex separator ``S`` of the component (a
    connected set avoiding ``S`` lies in one side; the other side would be undominated), so
    ``sum_{s in S} x_s >= 1`` is valid; articulation points (1-vertex separators) are fixed to 1.
    While the MILP's solution is disconnected, a minimal separator between each of its
    components and the others, avoiding the solution, is added and the MILP re-solved,
    warm-started from the best connected solution known (``connected_candidates`` and greedy
    repairs of each disconnected solution). Stops when the best connected solution meets the
    MILP's bound. Returns ``(mask (n,), CDS lower bound per component, stopped early)``.
    """
    result = np.zeros(graph.n, dtype=bool)
    bounds = np.zeros(graph.num_components, dtype=np.int64)
    stopped = False
    for c, vertices in enumerate(graph.component_vertices()):
        sub = induced_subgraph(graph.adjacency, vertices)
        candidates = [cand[vertices] for cand in connected_candidates]
        best = min(candidates, key=lambda mask: (int(np.count_nonzero(mask)), 0))
        local_result, bound, local_stopped = _exact_component(
            sub,
            cover_number,
            forced[vertices],
            dominating[vertices],
            best,
            int(initial_bounds[c]),
            clock=clock,
            mip_gap=mip_gap,
        )
        result[vertices[local_result]] = True
        bounds[c] = bound
        stopped = stopped or local_stopped
    return result, bounds, stopped


def _exact_component(
    adjacency: sp.csr_matrix,
    cover_number: int,
    forced: np.ndarray,
    first_solution: np.ndarray,
    best: np.ndarray,
    initial_bound: int,
    *,
    clock: _Clock,
    mip_gap: float,
) -> tuple[np.ndarray, int, bool]:
    n = adjacency.shape[0]
    indptr = adjacency.indptr.astype(np.int64)
    indices = adjacency.indices.astype(np.int64)
    fixed = forced | articulation_points(indptr, indices)
    best = best.copy()
    bound = max(initial_bound, int(np.count_nonzero(fixed)))
    cuts: list[np.ndarray] = []
    seen: set[bytes] = set()

    def add_cuts(new_cuts: list[np.ndarray]) -> None:
        for cut in new_cuts:
            key = cut.tobytes()
            if key not in seen:
                seen.add(key)
                cuts.append(cut)

    # Layers of breadth-first searches from the periphery cut long (street-like) graphs across
    # everywhere, so the first MILP already cannot leave gaps along them.
    for source in _peripheral_vertices(indptr, indices, count=3):
        add_cuts(layer_cuts(indptr, indices, np.array([source]), max_depth=None))
    pending = [first_solution]
    while True:
        for solution_mask in pending:
            count, labels = _selection_labels(adjacency, solution_mask)
            if count == 1:
                if np.count_nonzero(solution_mask) < np.count_nonzero(best):
                    best = solution_mask.copy()
                continue
            add_cuts(separator_cuts(indptr, indices, solution_mask, labels))
            for part in range(count):
                # Components of a dominating set are <= 3 hops apart: layers 2 and 3 around
                # each must be crossed too.
                members = np.flatnonzero(labels == part)
                add_cuts(layer_cuts(indptr, indices, members, max_depth=_LAYER_DEPTH))
            repaired = solution_mask.copy()
            repaired[greedy_connect(indptr, indices, solution_mask)] = True
            if np.count_nonzero(repaired) < np.count_nonzero(best):
                best = repaired
        if bound >= np.count_nonzero(best):
            return best, bound, False
        if clock.out_of_time():
            return best, bound, True
        matrix, lower = _cut_model(adjacency, cover_number, cuts)
        incumbents: list[np.ndarray] = []
        best_size = int(np.count_nonzero(best))

        def on_incumbent(
            x: np.ndarray, floor: int = bound, ceiling: int = best_size, found: list = incumbents
        ) -> bool:
            # Row generation needs a full solve only for the bound: a disconnected incumbent
            # smaller than the best connected set is cut off at once (stop, add its cuts,
            # re-solve), and a connected one at the proven bound ends the search.
            mask = x > 0.5
            size = int(np.count_nonzero(mask))
            if size >= ceiling or not np.all(adjacency @ mask >= cover_number):
                return False
            found.append(mask)
            connected = _selection_labels(adjacency, mask)[0] == 1
            return size <= floor if connected else True

        solution = solve_milp(
            np.ones(n),
            matrix,
            lower,
            col_lower=fixed.astype(np.float64),
            integer=True,
            time_limit=clock.remaining(),
            mip_gap=mip_gap,
            warm_start=best.astype(np.float64),
            should_stop=clock.should_stop,
            on_incumbent=on_incumbent,
            deadline=clock.solver_deadline(),
        )
        bound = max(bound, _ceil_bound(solution.lower_bound))
        if solution.x is None:
            return best, bound, True
        solution_mask = solution.x > 0.5
        pending = [*incumbents, solution_mask]
        count, _ = _selection_labels(adjacency, solution_mask)
        if count == 1 and solution.optimal:
            # A connected optimum of the relaxation is the CDS optimum.
            if np.count_nonzero(solution_mask) < np.count_nonzero(best):
                best = solution_mask.copy()
            return best, bound, False
        if count == 1 and bound < np.count_nonzero(best) and not incumbents:
            # The MILP stopped at its gap or time limit and more cuts cannot tighten it; only
            # the second is the time limit's doing.
            return best, bound, not solution.optimal


def _selection_labels(adjacency: sp.csr_matrix, mask: np.ndarray) -> tuple[int, np.ndarray]:
    chosen = np.flatnonzero(mask)
    labels = np.full(adjacency.shape[0], -1, dtype=np.int64)
    if chosen.size == 0:
        return 0, labels
    count, sub_labels = connected_components(induced_subgraph(adjacency, chosen))
    labels[chosen] = sub_labels
    return count, labels


def _cut_model(
    adjacency: sp.csr_matrix, cover_number: int, cuts: list[np.ndarray]
) -> tuple[sp.csr_matrix, np.ndarray]:
    n = adjacency.shape[0]
    lower = np.full(n, float(cover_number))
    if not cuts:
        return adjacency, lower
    rows = np.repeat(np.arange(len(cuts)), [cut.size for cut in cuts])
    cut_matrix = sp.csr_matrix(
        (np.ones(rows.size), (rows, np.concatenate(cuts))), shape=(len(cuts), n)
    )
    return sp.vstack([adjacency, cut_matrix], format="csr"), np.concatenate(
        [lower, np.ones(len(cuts))]
    )


def separator_cuts(
    indptr: np.ndarray, indices: np.ndarray, in_set: np.ndarray, labels: np.ndarray
) -> list[np.ndarray]:
    """Minimal vertex separators avoiding a disconnected set, one per pair of its parts.

    For a component ``C`` of the set, ``N(C)`` avoids the set and separates ``C`` from the rest.
    For each component ``B`` of ``G - N(C)`` holding other set vertices, ``S1 = N(C) & N(B)``
    still separates them, and ``S2 = S1 & N(A)``, with ``A`` the component of ``G - S1``
    holding ``C``, is a minimal ``C``-``B`` separator (the classic two-step shrinking). Each cut
    is a sorted index array ``(s,)`` with ``sum(x[S]) >= 1`` violated by ``in_set``.
    """
    adjacency = _binary(indptr, indices)
    cuts: list[np.ndarray] = []
    set_labels = np.unique(labels[labels >= 0])
    for part in set_labels.tolist():
        members = np.flatnonzero(labels == part)
        _, around = gather_neighbours(indptr, indices, members)
        boundary = np.unique(around[labels[around] != part])
        side_labels = _components_without(adjacency, boundary)
        inside = side_labels[members[0]]
        others = np.unique(side_labels[(labels >= 0) & (labels != part)])
        for other in others.tolist():
            if other == inside:
                continue  # cannot happen: N(C) separates C from the rest of the set
            other_side = np.flatnonzero(side_labels == other)
            _, around_other = gather_neighbours(indptr, indices, other_side)
            first_cut = np.intersect1d(boundary, around_other)
            reach = _components_without(adjacency, first_cut)
            c_side = np.flatnonzero(reach == reach[members[0]])
            _, around_c = gather_neighbours(indptr, indices, c_side)
            cut = np.intersect1d(first_cut, around_c)
            if cut.size:
                cuts.append(cut)
    return cuts


_LAYER_DEPTH: int | None = 3


def layer_cuts(
    indptr: np.ndarray, indices: np.ndarray, sources: np.ndarray, *, max_depth: int | None
) -> list[np.ndarray]:
    """Vertex separators from the breadth-first layers around a connected vertex set.

    With ``L_d`` the vertices at distance ``d`` from ``sources``, every component ``B`` of the
    vertices farther than ``d`` is separated from the sources by ``L_d & N(B)``; that set is a
    minimal separator (each of its vertices touches ``B`` and, by the BFS, the connected near
    side). Returns those separators for ``d = 1 .. max_depth`` (all depths when None).
    """
    n = int(indptr.size - 1)
    adjacency = _binary(indptr, indices)
    distance = np.full(n, -1, dtype=np.int64)
    distance[sources] = 0
    frontier = np.asarray(sources, dtype=np.int64)
    depth = 0
    while frontier.size and (max_depth is None or depth < max_depth + 1):
        _, around = gather_neighbours(indptr, indices, frontier)
        frontier = np.unique(around[distance[around] < 0])
        depth += 1
        distance[frontier] = depth
    cuts: list[np.ndarray] = []
    last = depth if max_depth is None else min(depth, max_depth)
    unreached = distance < 0
    for d in range(1, last + 1):
        far = np.flatnonzero((distance > d) | unreached)
        if far.size == 0:
            break
        count, labels = connected_components(induced_subgraph(adjacency, far))
        owner, around = gather_neighbours(indptr, indices, far)
        on_layer = distance[around] == d
        keys = np.unique(labels[owner[on_layer]] * n + around[on_layer])
        part, vertex = keys // n, keys % n
        bounds = np.searchsorted(part, np.arange(count + 1))
        cuts.extend(
            vertex[bounds[c] : bounds[c + 1]] for c in range(count) if bounds[c + 1] > bounds[c]
        )
    return cuts


def _peripheral_vertices(indptr: np.ndarray, indices: np.ndarray, *, count: int) -> list[int]:
    """Far-apart vertices by repeated BFS sweeps (each farthest from those found so far)."""
    n = int(indptr.size - 1)
    found: list[int] = []
    sources = np.array([0], dtype=np.int64)
    for _ in range(count + 1):
        distance = np.full(n, -1, dtype=np.int64)
        distance[sources] = 0
        frontier = sources
        while frontier.size:
            _, around = gather_neighbours(indptr, indices, frontier)
            nxt = np.unique(around[distance[around] < 0])
            if nxt.size == 0:
                break
            distance[nxt] = distance[frontier[0]] + 1
            frontier = nxt
        farthest = int(frontier[0])
        if farthest in found:
            break
        if not found:
            found.append(farthest)  # the first sweep from vertex 0 only finds a start
            sources = np.array([farthest], dtype=np.int64)
            continue
        found.append(farthest)
        sources = np.array(found, dtype=np.int64)
    return found[:count]


def _components_without(adjacency: sp.csr_matrix, removed: np.ndarray) -> np.ndarray:
    """Component labels of ``G - removed`` (``(n,)``; removed vertices get their own labels)."""
    keep = np.ones(adjacency.shape[0])
    keep[removed] = 0.0
    scale = sp.diags(keep)
    _, labels = connected_components(sp.csr_matrix(scale @ adjacency @ scale))
    return labels


def articulation_points(indptr: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Cut vertices of an undirected graph (iterative Hopcroft-Tarjan), mask ``(n,)``.

    Every CDS of a connected graph contains them (each is a 1-vertex separator).
    """
    n = int(indptr.size - 1)
    order = np.full(n, -1, dtype=np.int64)
    low = np.zeros(n, dtype=np.int64)
    cut = np.zeros(n, dtype=bool)
    ptr = indptr[:-1].copy()
    end = indptr[1:]
    parent = np.full(n, -1, dtype=np.int64)
    counter = 0
    order_list = order.tolist()
    low_list = low.tolist()
    parent_list = parent.tolist()
    ptr_list = ptr.tolist()
    end_list = end.tolist()
    neighbours = indices.tolist()
    for root in range(n):
        if order_list[root] >= 0:
            continue
        order_list[root] = low_list[root] = counter
        counter += 1
        root_children = 0
        stack = [root]
        while stack:
            v = stack[-1]
            if ptr_list[v] < end_list[v]:
                w = neighbours[ptr_list[v]]
                ptr_list[v] += 1
                if order_list[w] < 0:
                    parent_list[w] = v
                    order_list[w] = low_list[w] = counter
                    counter += 1
                    if v == root:
                        root_children += 1
                    stack.append(w)
                elif w != parent_list[v] and order_list[w] < low_list[v]:
                    low_list[v] = order_list[w]
            else:
                stack.pop()
                p = parent_list[v]
                if p >= 0:
                    if low_list[v] < low_list[p]:
                        low_list[p] = low_list[v]
                    if p != root and low_list[v] >= order_list[p]:
                        cut[p] = True
        if root_children > 1:
            cut[root] = True
    return cut
