"""Keyframe selection against brute force, known graph invariants and property tests.

Brute force enumerates every subset of the pre-processed graph (at most 12 vertices, so 4096
subsets) to get the minimum dominating set (every vertex has >= k chosen neighbours, the
diagonal is zero) and the minimum set that is also connected inside each graph component.
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from app.core import keyframe_kernels, keyframes
from app.core.errors import InputError
from app.core.graph import graph_from_similarity, induced_subgraph, uncoverable_vertices
from app.core.keyframes import (
    _LocalGraph,
    articulation_points,
    cutting_plane_bound,
    decomposition_bound,
    forced_vertices,
    greedy_connect,
    greedy_dominating_set,
    local_search_dominating_set,
    lp_dual_bound,
    search_in_windows,
    select_keyframes,
    separator_cuts,
)
from app.core.milp import solve_milp
from app.core.warmup import warm_up_kernels


@pytest.fixture(scope="module", autouse=True)
def _kernels_compiled() -> None:
    # The time-limited tests below measure the solvers, not numba: with a cold cache the first
    # one to reach the search and cut kernels compiled them inside its limit (the clustered-
    # graph test, 8 s, failed that way when run first after a kernel edit).
    warm_up_kernels()


def _graph(dense: np.ndarray):
    n = dense.shape[0]
    return graph_from_similarity(
        sp.csr_matrix(dense.astype(float)), [f"v{i}" for i in range(n)], threshold=None
    )


def _random_dense(rng: np.random.Generator, n: int, p: float) -> np.ndarray:
    upper = np.triu(rng.random((n, n)) < p, 1)
    dense = (upper | upper.T).astype(np.int64)
    if dense.sum() == 0:
        dense[0, 1] = dense[1, 0] = 1
    return dense


def _peel(dense: np.ndarray, k: int) -> np.ndarray:
    alive = np.ones(dense.shape[0], dtype=bool)
    while True:
        bad = alive & (dense[:, alive].sum(axis=1) < k)
        if not bad.any():
            return alive
        alive &= ~bad


def _components(dense: np.ndarray) -> int:
    return connected_components(sp.csr_matrix(dense), directed=False)[0]


def brute_force(dense: np.ndarray, k: int) -> tuple[int, int]:
    """(minimum DS size, minimum per-component-connected DS size) after pre-processing."""
    alive = np.flatnonzero(_peel(dense, k))
    if alive.size == 0:
        return 0, 0
    sub = dense[np.ix_(alive, alive)]
    m = alive.size
    subsets = ((np.arange(2**m)[:, None] >> np.arange(m)) & 1).astype(np.int64)
    feasible = ((subsets @ sub) >= k).all(axis=1)
    sizes = subsets.sum(axis=1)
    minimum_ds = int(sizes[feasible].min())
    graph_parts = _components(sub)
    for s in np.argsort(sizes, kind="stable"):
        if feasible[s]:
            chosen = np.flatnonzero(subsets[s])
            if _components(sub[np.ix_(chosen, chosen)]) == graph_parts:
                return minimum_ds, int(sizes[s])
    raise AssertionError("a connected graph always has a CDS")


def assert_valid(dense: np.ndarray, result, k: int, connect: bool) -> None:
    """Coverage, pre-processing, connectivity and certificate of a result (independent)."""
    index = {f"v{i}": i for i in range(dense.shape[0])}
    alive = _peel(dense, k)
    assert sorted(index[v] for v in result.removed) == np.flatnonzero(~alive).tolist()
    chosen = np.zeros(dense.shape[0], dtype=bool)
    chosen[[index[v] for v in result.selected]] = True
    assert not (chosen & ~alive).any()
    assert ((dense[alive][:, chosen]).sum(axis=1) >= k).all()
    assert len(set(result.selected)) == result.size
    assert result.lower_bound <= result.size
    assert result.optimal == (result.lower_bound == result.size) or not result.optimal
    if result.optimal:
        assert result.lower_bound == result.size
    sub = dense[np.ix_(alive, alive)]
    parts = _components(sub) if alive.any() else 0
    assert result.graph_components == parts
    if connect and alive.any():
        picked = np.flatnonzero(chosen)
        assert _components(dense[np.ix_(picked, picked)]) == parts
        assert result.selected_components == [1] * parts


@pytest.mark.parametrize("seed", range(16))
def test_ilp_and_exact_match_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 13))
    dense = _random_dense(rng, n, rng.uniform(0.2, 0.7))
    for k in (1, 2, 3):
        minimum_ds, minimum_cds = brute_force(dense, k)
        graph = _graph(dense)
        ilp = select_keyframes(graph, cover_number=k, method="ilp", connect=False)
        assert ilp.size == minimum_ds and ilp.optimal
        assert_valid(dense, ilp, k, connect=False)
        exact = select_keyframes(graph, cover_number=k, method="exact")
        assert exact.size == minimum_cds and exact.optimal
        assert_valid(dense, exact, k, connect=True)
        for method in ("greedy", "ilp"):
            connected = select_keyframes(graph, cover_number=k, method=method)
            assert_valid(dense, connected, k, connect=True)
            assert connected.size >= minimum_cds
            assert connected.lower_bound <= minimum_ds


def _path(n: int) -> np.ndarray:
    dense = np.zeros((n, n), dtype=np.int64)
    i = np.arange(n - 1)
    dense[i, i + 1] = dense[i + 1, i] = 1
    return dense


def _cycle(n: int) -> np.ndarray:
    dense = _path(n)
    dense[0, n - 1] = dense[n - 1, 0] = 1
    return dense


def _total_domination_of_path_or_cycle(n: int) -> int:
    return n // 2 + -(-n // 4) - n // 4


@pytest.mark.parametrize("n", range(2, 11))
def test_known_total_domination_numbers_of_paths_and_cycles(n: int) -> None:
    formula = _total_domination_of_path_or_cycle(n)
    shapes = [_path(n)] + ([_cycle(n)] if n >= 3 else [])
    for dense in shapes:
        minimum_ds, minimum_cds = brute_force(dense, 1)
        assert minimum_ds == formula  # the formula checked by brute force first
        result = select_keyframes(_graph(dense), method="ilp", connect=False)
        assert result.size == formula and result.optimal
        # The connected version on a path/cycle: every vertex but two (or 2 when n <= 3).
        assert minimum_cds == max(n - 2, 2)
        exact = select_keyframes(_graph(dense), method="exact")
        assert exact.size == max(n - 2, 2) and exact.optimal


@pytest.mark.parametrize("n", [2, 3, 5, 9])
def test_known_values_of_stars_and_complete_graphs(n: int) -> None:
    star = np.zeros((n + 1, n + 1), dtype=np.int64)
    star[0, 1:] = star[1:, 0] = 1
    complete = 1 - np.eye(n, dtype=np.int64)
    for dense in (star, complete):
        assert brute_force(dense, 1) == (2, 2)
        for method in ("greedy", "ilp", "exact"):
            result = select_keyframes(_graph(dense), method=method)
            assert result.size == 2
            assert_valid(dense, result, 1, connect=True)
    # The leaves of a star force its centre: the reduction alone proves the optimum.
    local = _LocalGraph.from_adjacency(sp.csr_matrix(star.astype(float)))
    forced, _ = forced_vertices(local, 1)
    assert forced[0] and forced.sum() == (1 if n > 1 else 2)


def _reference_greedy(dense: np.ndarray, k: int) -> list[int]:
    """Algorithm 1 with fractional coverage, sequential, ties to the smallest index; the picks
    in pick order."""
    need = np.full(dense.shape[0], k)
    chosen: list[int] = []
    while need.sum() > 0:
        gains = dense @ need
        gains[chosen] = -1
        best = int(np.argmax(gains))  # argmax returns the first (smallest) index on ties
        chosen.append(best)
        need = np.maximum(need - dense[best], 0)
    return chosen


def _coverable_instances(dense: np.ndarray, cover_numbers: tuple[int, ...]):
    """``(k, sub, indptr, indices)`` per cover number: the pre-processed graph (uncoverable
    vertices peeled), dense and as int64 CSR arrays; skipped when nothing is left."""
    for k in cover_numbers:
        alive = np.flatnonzero(_peel(dense, k))
        if alive.size == 0:
            continue
        sub = dense[np.ix_(alive, alive)]
        matrix = sp.csr_matrix(sub.astype(float))
        yield k, sub, matrix.indptr.astype(np.int64), matrix.indices.astype(np.int64)


@pytest.mark.parametrize("seed", range(12))
def test_greedy_equals_the_sequential_algorithm(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    dense = _random_dense(rng, int(rng.integers(10, 120)), rng.uniform(0.03, 0.2))
    for k, sub, indptr, indices in _coverable_instances(dense, (1, 2, 3)):
        expected = _reference_greedy(sub, k)
        picked = greedy_dominating_set(indptr, indices, k)
        assert set(np.flatnonzero(picked).tolist()) == set(expected)
        # The same picks in the same order whichever way the next pick is found: the scan
        # over all keys (graphs of up to SCAN_MAX_VERTICES vertices) and the lazy heap.
        for scan_max_vertices in (keyframe_kernels.SCAN_MAX_VERTICES, 0):
            order = keyframe_kernels.greedy_cover_order(indptr, indices, k, scan_max_vertices)
            assert order.tolist() == expected


def test_greedy_on_a_graph_above_the_scan_limit_takes_the_same_picks_by_heap() -> None:
    # Above SCAN_MAX_VERTICES the public greedy finds each pick on the lazy heap (switching to
    # a scan while picks are dense); its picks must be the scan's, which the test above checks
    # against the sequential algorithm.
    rng = np.random.default_rng(7)
    n = keyframe_kernels.SCAN_MAX_VERTICES + 3000
    points = rng.random((n, 2))
    pairs = cKDTree(points).query_pairs(r=0.012, output_type="ndarray")
    graph = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    graph = (graph + graph.T).tocsr()
    for k in (1, 2):
        keep = np.flatnonzero(np.diff(graph.indptr) >= k)
        sub = sp.csr_matrix(graph[keep][:, keep])
        while (np.diff(sub.indptr) < k).any():  # peel to >= k neighbours, as pre-processing does
            keep = np.flatnonzero(np.diff(sub.indptr) >= k)
            sub = sp.csr_matrix(sub[keep][:, keep])
        indptr, indices = sub.indptr.astype(np.int64), sub.indices.astype(np.int64)
        assert indptr.size - 1 > keyframe_kernels.SCAN_MAX_VERTICES
        scanned = keyframe_kernels.greedy_cover_order(indptr, indices, k, indptr.size)
        picked = greedy_dominating_set(indptr, indices, k)
        assert np.array_equal(np.flatnonzero(picked), np.sort(scanned))
        assert (sub[:, picked].sum(axis=1) >= k).all()


def _best_first_bridge(dense: np.ndarray, in_set: np.ndarray) -> tuple[int, list[int]]:
    """Brute force: (gain, vertices) of the bridge greedy_connect must add first."""
    chosen = np.flatnonzero(in_set)
    _, labels = connected_components(sp.csr_matrix(dense[np.ix_(chosen, chosen)]), directed=False)
    label = {int(v): int(c) for v, c in zip(chosen, labels, strict=True)}

    def touched(v: int) -> set[int]:
        return {label[w] for w in np.flatnonzero(dense[v]) if w in label}

    candidates = []
    outside = np.flatnonzero(~in_set)
    for v in outside:
        candidates.append((-len(touched(v)), 0, int(v), int(v), [int(v)]))
    for v, x in itertools.permutations(outside.tolist(), 2):
        if dense[v, x]:
            candidates.append((-len(touched(v) | touched(x)), 1, v, x, [v, x]))
    if not candidates:
        return 0, []
    best = min(candidates)
    return -best[0], best[4]


@pytest.mark.parametrize("seed", range(15))
def test_greedy_connect_adds_the_bridge_joining_most_components_first(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    dense = _random_dense(rng, int(rng.integers(8, 40)), rng.uniform(0.05, 0.25))
    alive = np.flatnonzero(_peel(dense, 1))
    sub = dense[np.ix_(alive, alive)]
    matrix = sp.csr_matrix(sub.astype(float))
    indptr, indices = matrix.indptr.astype(np.int64), matrix.indices.astype(np.int64)
    # A dominating set with many components: the ILP optimum of Eq. (2).
    solution = solve_milp(np.ones(alive.size), matrix, np.ones(alive.size))
    in_set = solution.x > 0.5
    added = greedy_connect(indptr, indices, in_set).tolist()
    connected = in_set.copy()
    connected[added] = True
    picked = np.flatnonzero(connected)
    assert _components(sub[np.ix_(picked, picked)]) == _components(sub)
    gain, first = _best_first_bridge(sub, in_set)
    if gain >= 2:
        assert added[: len(first)] == first
    else:
        assert added == []


def _reference_connect(dense: np.ndarray, in_set: np.ndarray) -> list[int]:
    """Algorithm 1 step III from scratch each step: every bridge re-scored, best one added."""
    in_set = in_set.copy()
    added: list[int] = []
    while True:
        chosen = np.flatnonzero(in_set)
        sub = sp.csr_matrix(dense[np.ix_(chosen, chosen)])
        labels = connected_components(sub, directed=False)[1]
        label = dict(zip(chosen.tolist(), labels.tolist(), strict=True))
        touched = [{label[w] for w in np.flatnonzero(row) if w in label} for row in dense]
        best = (0, 0, 0, 0, [])
        for v in np.flatnonzero(~in_set).tolist():
            best = min(best, (-len(touched[v]), 0, v, v, [v]))
            for x in np.flatnonzero(dense[v] & ~in_set).tolist():
                best = min(best, (-len(touched[v] | touched[x]), 1, v, x, [v, x]))
        if -best[0] < 2:
            return added
        in_set[best[4]] = True
        added.extend(best[4])


@pytest.mark.parametrize("seed", range(12))
def test_greedy_connect_equals_the_from_scratch_rule_and_connects(seed: int) -> None:
    rng = np.random.default_rng(500 + seed)
    n = int(rng.integers(10, 60))
    dense = _random_dense(rng, n, rng.uniform(0.04, 0.15))
    for k, sub, indptr, indices in _coverable_instances(dense, (1, 2, 3)):
        # Sparse dominating sets (many components): pruned greedy and the ILP optimum.
        pruned = greedy_dominating_set(indptr, indices, k, prune=True)
        size = sub.shape[0]
        matrix = sp.csr_matrix(sub.astype(float))
        optimum = solve_milp(np.ones(size), matrix, np.full(size, float(k))).x > 0.5
        for in_set in (pruned, optimum):
            added = greedy_connect(indptr, indices, in_set).tolist()
            assert added == _reference_connect(sub, in_set)
            connected = in_set.copy()
            connected[added] = True
            picked = np.flatnonzero(connected)
            assert _components(sub[np.ix_(picked, picked)]) == _components(sub)


@pytest.mark.parametrize("seed", [250, 253, 260, 265, 273, 281, 290, 292])
def test_greedy_connect_order_on_geometric_graphs_and_partial_sets(seed: int) -> None:
    # Street-like (geometric) graphs and thinned sets make gains rise two hops from a bridge,
    # which the lazy heap must notice (these seeds catch a kernel that does not).
    rng = np.random.default_rng(seed)
    n = int(rng.integers(20, 80))
    points = rng.random((n, 2))
    distance = np.linalg.norm(points[:, None] - points[None], axis=2)
    dense = ((distance < rng.uniform(0.12, 0.3)) & (distance > 0)).astype(np.int64)
    for k, sub, indptr, indices in _coverable_instances(dense, (1, 2)):
        pruned = greedy_dominating_set(indptr, indices, k, prune=True)
        for thinned in range(3):
            in_set = pruned.copy()
            if thinned:
                chosen = np.flatnonzero(in_set)
                in_set[rng.choice(chosen, max(1, chosen.size // 3), replace=False)] = False
            added = greedy_connect(indptr, indices, in_set).tolist()
            assert added == _reference_connect(sub, in_set)


@pytest.mark.parametrize("seed", range(12))
def test_pruning_keeps_coverage_and_never_grows_the_set(seed: int) -> None:
    rng = np.random.default_rng(600 + seed)
    dense = _random_dense(rng, int(rng.integers(10, 150)), rng.uniform(0.03, 0.3))
    for k, sub, indptr, indices in _coverable_instances(dense, (1, 2, 3)):
        plain = greedy_dominating_set(indptr, indices, k)
        pruned = greedy_dominating_set(indptr, indices, k, prune=True)
        assert not (pruned & ~plain).any()
        assert (sub[:, pruned].sum(axis=1) >= k).all()
        # minimal: dropping any one more vertex leaves some vertex short
        for v in np.flatnonzero(pruned):
            without = pruned.copy()
            without[v] = False
            assert (sub[:, without].sum(axis=1) < k).any()


def test_disconnected_graph_is_connected_per_component() -> None:
    dense = np.zeros((12, 12), dtype=np.int64)
    dense[:6, :6] = _path(6)
    dense[6:, 6:] = _cycle(6)
    for method in ("greedy", "ilp", "exact"):
        result = select_keyframes(_graph(dense), method=method)
        assert result.graph_components == 2
        assert result.selected_components == [1, 1]
        assert_valid(dense, result, 1, connect=True)
    assert select_keyframes(_graph(dense), method="exact").size == 4 + 4


def test_preprocessing_reports_removed_vertices() -> None:
    # A triangle with a pendant path: for k = 2 the path peels away, the triangle stays.
    dense = np.zeros((6, 6), dtype=np.int64)
    for a, b in [(0, 1), (1, 2), (0, 2), (2, 3), (3, 4), (4, 5)]:
        dense[a, b] = dense[b, a] = 1
    result = select_keyframes(_graph(dense), cover_number=2, method="exact")
    assert result.removed == ["v3", "v4", "v5"]
    assert sorted(result.selected) == ["v0", "v1", "v2"] and result.optimal
    everything = select_keyframes(_graph(_path(5)), cover_number=2)
    assert everything.selected == [] and len(everything.removed) == 5
    assert everything.graph_components == 0 and everything.optimal


def test_dual_bound_never_exceeds_the_lp_relaxation() -> None:
    rng = np.random.default_rng(7)
    for _ in range(4):
        dense = _random_dense(rng, 30, 0.15)
        for k in (1, 2):
            greedy = select_keyframes(_graph(dense), cover_number=k, method="greedy")
            alive = np.flatnonzero(_peel(dense, k))
            sub = sp.csr_matrix(dense[np.ix_(alive, alive)].astype(float))
            lp = solve_milp(np.ones(alive.size), sub, np.full(alive.size, k), integer=False)
            # per-component rounding may add < 1 per component over the plain LP value
            parts = _components(dense[np.ix_(alive, alive)])
            assert greedy.dominating_set_lower_bound <= lp.objective + parts + 1e-6
            ilp = select_keyframes(_graph(dense), cover_number=k, method="ilp", connect=False)
            assert greedy.dominating_set_lower_bound <= ilp.size


@pytest.mark.parametrize("seed", range(10))
def test_articulation_points_by_brute_force(seed: int) -> None:
    rng = np.random.default_rng(300 + seed)
    dense = _random_dense(rng, int(rng.integers(3, 30)), rng.uniform(0.05, 0.3))
    matrix = sp.csr_matrix(dense.astype(float))
    found = articulation_points(matrix.indptr.astype(np.int64), matrix.indices.astype(np.int64))
    base = _components(dense)
    for v in range(dense.shape[0]):
        rest = np.delete(np.arange(dense.shape[0]), v)
        isolated = int(dense[v].sum() == 0)
        splits = _components(dense[np.ix_(rest, rest)]) > base - isolated
        assert found[v] == splits


@pytest.mark.parametrize("seed", range(10))
def test_separator_cuts_are_minimal_separators_avoiding_the_set(seed: int) -> None:
    rng = np.random.default_rng(400 + seed)
    n = int(rng.integers(10, 40))
    dense = _path(n) | _random_dense(rng, n, 0.04)  # connected
    np.fill_diagonal(dense, 0)
    in_set = np.zeros(n, dtype=bool)
    in_set[[0, n - 1]] = True
    in_set[rng.integers(0, n, 3)] = True
    matrix = sp.csr_matrix(dense.astype(float))
    chosen = np.flatnonzero(in_set)
    count, sub_labels = connected_components(sp.csr_matrix(dense[np.ix_(chosen, chosen)]))
    if count < 2:
        return
    labels = np.full(n, -1)
    labels[chosen] = sub_labels
    cuts = separator_cuts(matrix.indptr, matrix.indices, in_set, labels)
    assert cuts
    for cut in cuts:
        assert not in_set[cut].any()

        def separates(cut_vertices: np.ndarray) -> bool:
            rest = np.setdiff1d(np.arange(n), cut_vertices)
            _, parts = connected_components(sp.csr_matrix(dense[np.ix_(rest, rest)]))
            part_of = dict(zip(rest.tolist(), parts.tolist(), strict=True))
            return len({part_of[v] for v in chosen}) > 1

        assert separates(cut)
        # minimal: each cut vertex touches two parts of G - cut that both hold set vertices
        rest = np.setdiff1d(np.arange(n), cut)
        _, parts = connected_components(sp.csr_matrix(dense[np.ix_(rest, rest)]))
        part_of = dict(zip(rest.tolist(), parts.tolist(), strict=True))
        holding = {part_of[v] for v in chosen}
        for v in cut:
            touched = {part_of[w] for w in np.flatnonzero(dense[v]) if w in part_of}
            assert len(touched & holding) >= 2


def test_time_limit_and_cancellation_return_valid_results() -> None:
    rng = np.random.default_rng(11)
    points = rng.random((250, 2))
    distance = np.linalg.norm(points[:, None] - points[None], axis=2)
    dense = ((distance < 0.1) & (distance > 0)).astype(np.int64)
    graph = _graph(dense)
    limited = select_keyframes(graph, method="exact", time_limit=0.2)
    assert_valid(dense, limited, 1, connect=True)
    assert limited.status in {"optimal", "time_limit"}
    stages: list[tuple[float, str]] = []
    stopped = select_keyframes(
        graph,
        cover_number=2,
        method="ilp",
        should_stop=lambda: True,
        progress=lambda fraction, stage: stages.append((fraction, stage)),
    )
    assert_valid(dense, stopped, 2, connect=True)
    assert stopped.status in {"optimal", "stopped"}
    fractions = [fraction for fraction, _ in stages]
    assert fractions == sorted(fractions) and fractions[0] == 0.0 and fractions[-1] == 1.0


def test_invalid_arguments() -> None:
    graph = _graph(_path(4))
    with pytest.raises(InputError) as error:
        select_keyframes(graph, cover_number=0)
    assert error.value.field == "cover_number"
    with pytest.raises(InputError, match="accepted: greedy, ilp, exact"):
        select_keyframes(graph, method="fast")
    with pytest.raises(InputError):
        select_keyframes(graph, time_limit=-1)
    with pytest.raises(InputError):
        select_keyframes(graph, mip_gap=float("nan"))


def test_to_dict_fields() -> None:
    result = select_keyframes(_graph(_cycle(8)), method="ilp").to_dict()
    for name in (
        "selected",
        "size",
        "dominating_set_size",
        "connectors_added",
        "removed",
        "graph_components",
        "selected_components",
        "lower_bound",
        "optimal",
        "method",
        "cover_number",
        "runtime_s",
    ):
        assert name in result
    assert result["size"] == len(result["selected"])
    assert result["size"] == result["dominating_set_size"] + result["connectors_added"]


@st.composite
def graphs(draw):
    n = draw(st.integers(2, 25))
    pairs = [(a, b) for a in range(n) for b in range(a + 1, n)]
    edges = draw(st.lists(st.sampled_from(pairs), min_size=1, max_size=min(len(pairs), 80)))
    dense = np.zeros((n, n), dtype=np.int64)
    for a, b in edges:
        dense[a, b] = dense[b, a] = 1
    return dense


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    dense=graphs(),
    k=st.integers(1, 3),
    method=st.sampled_from(["greedy", "ilp"]),
    connect=st.booleans(),
)
def test_every_output_covers_and_connects(dense, k, method, connect) -> None:
    result = select_keyframes(_graph(dense), cover_number=k, method=method, connect=connect)
    assert_valid(dense, result, k, connect=connect)


# --- issue 16: local search, LP certificate, the whole call's time limit -------------------


def _geometric_graph(n: int, degree: float, seed: int) -> np.ndarray:
    """Random geometric graph in the unit square with about ``degree`` neighbours per vertex."""
    rng = np.random.default_rng(seed)
    points = rng.random((n, 2))
    pairs = cKDTree(points).query_pairs(np.sqrt(degree / (np.pi * n)), output_type="ndarray")
    return pairs


def _csr(pairs: np.ndarray, n: int) -> sp.csr_matrix:
    upper = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return sp.csr_matrix(upper + upper.T)


@pytest.mark.parametrize("seed", range(16))
def test_local_search_reaches_the_brute_force_optimum(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    dense = _random_dense(rng, int(rng.integers(6, 13)), rng.uniform(0.2, 0.6))
    for k, sub, indptr, indices in _coverable_instances(dense, (1, 2, 3)):
        start = greedy_dominating_set(indptr, indices, k)
        local = _LocalGraph.from_adjacency(sp.csr_matrix(sub.astype(float)))
        forced, _ = forced_vertices(local, k)
        found = local_search_dominating_set(
            indptr, indices, k, start, fixed=forced, time_budget=math.inf, max_steps=3000
        )
        assert (sub[:, found].sum(axis=1) >= k).all()
        assert not (forced & ~found).any()
        assert found.sum() == brute_force(sub, k)[0]


@pytest.mark.parametrize("k", [1, 2, 3])
def test_local_search_improves_greedy_on_a_dense_geometric_graph(k: int) -> None:
    n = 1500
    adjacency = _csr(_geometric_graph(n, 30, seed=k), n)
    keep = np.flatnonzero(~uncoverable_vertices(adjacency, k))
    local = _LocalGraph.from_adjacency(induced_subgraph(adjacency, keep))
    greedy = greedy_dominating_set(local.indptr, local.indices, k, prune=True)
    found = local_search_dominating_set(
        local.indptr, local.indices, k, greedy, time_budget=math.inf, max_steps=20 * local.n
    )
    again = local_search_dominating_set(
        local.indptr, local.indices, k, greedy, time_budget=math.inf, max_steps=20 * local.n
    )
    assert np.array_equal(found, again)  # same seed and steps: the same set
    assert np.all(local.adjacency @ found >= k)
    # The LP relaxation (HiGHS simplex, an independent solver) bounds every feasible set.
    lp = solve_milp(np.ones(local.n), local.adjacency, np.full(local.n, k), integer=False)
    assert lp.objective - 1e-6 <= found.sum() < greedy.sum()


def _check_search_step(
    sub: np.ndarray, k: int, before: dict, state, step: int, flips: list[tuple[int, int]]
) -> bool:
    """One step of the swap search against its specification (``local_search_steps``'s
    docstring), from the state ``before`` it and the flips ``(time, vertex)`` of the steps
    before, recomputed from the dense graph; ``flips`` gets this step's. False when the step
    did nothing, as nothing could be dropped."""
    selected_before = before["selected"]
    fixed = state.flags[:, 1] == 1
    flipped = np.flatnonzero(state.changed_at == step)
    selected_after = state.flags[:, 0] == 1
    count = sub @ before["selected"].astype(np.int64)
    feasible = bool(np.all(count >= k))
    weight = before["weight"]
    loss = np.array([weight[(sub[v] == 1) & (count <= k)].sum() for v in range(len(sub))])
    # The drop: the member of least loss, ties to the unchanged longest; never a fixed one,
    # nor, in a swap, the vertex added in the previous step.
    eligible = selected_before & ~fixed
    if not feasible:
        eligible &= before["changed_at"] != step - 1
    dropped = [v for v in flipped if selected_before[v]]
    if not dropped:  # the search stops when it has nothing to drop
        assert flipped.size == 0 and not eligible.any()
        return False
    assert len(dropped) == 1
    drop = dropped[0]
    assert eligible[drop]
    key = [(loss[v], before["changed_at"][v]) for v in np.flatnonzero(eligible)]
    assert (loss[drop], before["changed_at"][drop]) == min(key)
    flips.append((2 * step, drop))
    added = [v for v in flipped if selected_after[v]]
    if feasible:
        assert added == []
        return True
    assert len(added) == 1
    pick = added[0]
    assert not fixed[pick]
    # The add: for some row short after the drop, its best neighbour by gain (ties: unchanged
    # longest) among those configuration checking allows, or by gain alone when it allows none.
    middle = count - sub[:, drop]
    gain = np.array([weight[(sub[z] == 1) & (middle < k)].sum() for z in range(len(sub))])
    changed_at = before["changed_at"].copy()
    changed_at[drop] = step
    selected_middle = selected_before.copy()
    selected_middle[drop] = False

    def allowed(z: int) -> bool:
        drops = [t for t, v in flips if v == z and t % 2 == 0]
        if not drops:
            return True
        two_hops = (sub @ sub[z]) > 0
        return any(t > drops[-1] and two_hops[v] for t, v in flips)

    def explains(r: int) -> bool:
        candidates = [z for z in np.flatnonzero(sub[r]) if not selected_middle[z] and not fixed[z]]
        free = [z for z in candidates if allowed(z)]
        if free:
            return pick in free and (gain[pick], -changed_at[pick]) == max(
                (gain[z], -changed_at[z]) for z in free
            )
        return gain[pick] == max(gain[z] for z in candidates)

    assert any(explains(r) for r in np.flatnonzero((middle < k) & (sub[pick] == 1)))
    flips.append((2 * step + 1, pick))
    return True


@pytest.mark.parametrize("seed", range(6))
def test_each_step_of_the_local_search_meets_its_specification(seed: int) -> None:
    # Step by step, against the rules recomputed from the dense graph: the scores the kernel
    # keeps incrementally, its drop and add choices and configuration checking (CC2), which
    # it reads from per-row flip times instead of flags.
    rng = np.random.default_rng(700 + seed)
    dense = _random_dense(rng, int(rng.integers(20, 40)), rng.uniform(0.15, 0.35))
    checked: list[int] = []
    for k, sub, indptr, indices in _coverable_instances(dense, (1, 2, 3)):
        start = greedy_dominating_set(indptr, indices, k)
        fixed = rng.random(sub.shape[0]) < 0.15
        state = keyframes._SearchState(indptr, indices, k, start, fixed, seed=seed)
        flips: list[tuple[int, int]] = []
        steps = 0
        for step in range(1, 301):
            before = {
                "selected": state.flags[:, 0] == 1,
                "weight": state.weight.copy(),
                "changed_at": state.changed_at.copy(),
            }
            state.run(1)
            if not _check_search_step(sub, k, before, state, step, flips):
                break
            steps += 1
            selected = (state.flags[:, 0] == 1).astype(np.int64)
            assert np.array_equal(state.count, sub @ selected)
            # The rows still short after a swap gained a unit of weight, the others none.
            swapped = not np.all(sub @ before["selected"].astype(np.int64) >= k)
            short = state.count < k
            assert np.array_equal(state.weight, before["weight"] + (short if swapped else 0))
            loss, gain = np.zeros_like(state.loss), np.zeros_like(state.gain)
            keyframe_kernels.search_scores(
                indptr, indices, k, state.count, state.weight, loss, gain
            )
            assert np.array_equal(state.loss, loss) and np.array_equal(state.gain, gain)
            assert np.all(sub[:, state.best].sum(axis=1) >= k)
            assert not np.any(fixed & (state.best != start))
        checked.append(steps)
    assert sum(checked) >= 300  # the checks ran, not just the first few steps


def test_local_search_rejects_an_infeasible_start() -> None:
    indptr, indices = np.array([0, 1, 2]), np.array([1, 0])
    with pytest.raises(ValueError, match="feasible"):
        local_search_dominating_set(indptr, indices, 1, np.array([True, False]), time_budget=1.0)


@pytest.mark.parametrize("seed", range(8))
def test_lp_dual_bound_is_the_lp_value_and_below_the_optimum(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    dense = _random_dense(rng, int(rng.integers(6, 13)), rng.uniform(0.2, 0.6))
    for k, sub, _, _ in _coverable_instances(dense, (1, 2, 3)):
        matrix = sp.csr_matrix(sub.astype(float))
        demand = np.full(sub.shape[0], float(k))
        bound = lp_dual_bound(matrix, demand, time_limit=None)
        lp = solve_milp(np.ones(sub.shape[0]), matrix, demand, integer=False, solver="simplex")
        assert bound == pytest.approx(lp.objective, abs=1e-5)
        assert bound <= brute_force(sub, k)[0] + 1e-9


def test_lp_dual_bound_from_a_stopped_solver_is_still_a_bound() -> None:
    n = 1500
    adjacency = _csr(_geometric_graph(n, 30, seed=5), n)
    keep = np.flatnonzero(~uncoverable_vertices(adjacency, 1))
    matrix = induced_subgraph(adjacency, keep)
    demand = np.ones(keep.size)
    lp = solve_milp(np.ones(keep.size), matrix, demand, integer=False, solver="simplex")
    for limit in (1e-3, 0.05, None):
        bound = lp_dual_bound(matrix, demand, time_limit=limit)
        assert bound <= lp.objective + 1e-6  # weak duality, whatever the duals were


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("connect", [False, True])
def test_time_limit_bounds_the_whole_ilp_call(connect: bool, threads: int, monkeypatch) -> None:
    # On two threads the big component's search in windows runs beside its bound work, to the
    # end of its share of the time (three quarters of it when a connection follows).
    monkeypatch.setattr(keyframes, "_THREADS", threads)
    n = 3000
    graph = _graph_from_pairs(_geometric_graph(n, 30, seed=9), n)
    select_keyframes(graph, method="ilp", time_limit=0.5)  # compiled kernels loaded
    greedy = select_keyframes(graph, method="greedy", connect=connect)
    for limit in (1.0, 3.0):
        started = time.perf_counter()
        result = select_keyframes(graph, method="ilp", connect=connect, time_limit=limit)
        elapsed = time.perf_counter() - started
        assert elapsed <= max(1.1 * limit, limit + 2.0)
        assert not result.optimal and result.status == "time_limit"
        assert result.lower_bound < result.size
        assert len(result.dominating_set) < len(greedy.dominating_set)
        if threads == 1:  # on two, the big component is searched on its thread (below)
            assert result.timings_s["local_search"] > 0


def test_on_two_cores_a_big_components_bound_work_starts_at_once(monkeypatch) -> None:
    # The search before the ILP took 8 % of the call on one core while the other waited (~5 s
    # of 60 on a city graph): on two cores a big component is searched on its thread beside
    # its bound work instead, so the cuts start right after the pre-processing.
    monkeypatch.setattr(keyframes, "_THREADS", 2)
    n = 3000
    graph = _graph_from_pairs(_geometric_graph(n, 30, seed=9), n)
    greedy = select_keyframes(graph, method="greedy", connect=False)
    cuts_started: list[float] = []
    real_cutting_plane_bound = keyframes.cutting_plane_bound

    def recorded(*args, **kwargs):
        cuts_started.append(time.perf_counter())
        return real_cutting_plane_bound(*args, **kwargs)

    monkeypatch.setattr(keyframes, "cutting_plane_bound", recorded)
    limit = 5.0
    started = time.perf_counter()
    result = select_keyframes(graph, method="ilp", connect=False, time_limit=limit)
    assert len(cuts_started) == 1  # one big component
    assert cuts_started[0] - started < 0.5 * keyframes._SEARCH_TIME_SHARE * limit
    assert len(result.dominating_set) < len(greedy.dominating_set)  # searched on its thread
    assert result.runtime_s <= limit + 0.5


def test_time_limit_status_only_when_the_call_ran_out_of_time() -> None:
    # Regression: a hard component that used up its share of the time (here a quarter: a
    # bigger component, a ring whose vertices are all forced, takes none) made the call report
    # "time_limit" after half of its limit; the time left goes to that component again now.
    n_hard, n_ring = 300, 900
    ring = np.arange(n_ring)
    pairs = np.concatenate(
        [_geometric_graph(n_hard, 30, seed=9), np.stack([ring, (ring + 1) % n_ring], 1) + n_hard]
    )
    graph = _graph_from_pairs(pairs, n_hard + n_ring)
    options = {"cover_number": 2, "method": "ilp", "connect": False}
    select_keyframes(graph, **options, time_limit=1.0)  # compiled kernels loaded
    limit = 3.0
    result = select_keyframes(graph, **options, time_limit=limit)
    assert result.status in {"optimal", "time_limit"}
    if result.status == "time_limit":
        assert 0.9 * limit <= result.runtime_s <= limit + 0.5


def test_a_small_graph_is_solved_in_a_moment_whatever_the_time_limit() -> None:
    # The local search took 30% of the time left whatever the graph: 8.9 s of a 30 s limit on
    # the README's 22-image dataset, which HiGHS then solved in 20 ms.
    n = 40
    graph = _graph_from_pairs(_geometric_graph(n, 6, seed=3), n)
    select_keyframes(graph, method="ilp", time_limit=1.0)  # compiled kernels loaded
    started = time.perf_counter()
    result = select_keyframes(graph, method="ilp", time_limit=30.0)
    assert time.perf_counter() - started < 2.0
    assert result.timings_s["local_search"] < 1.0
    assert result.dominating_set_optimal


def _graph_from_pairs(pairs: np.ndarray, n: int):
    return graph_from_similarity(_csr(pairs, n), [f"v{i}" for i in range(n)], threshold=None)


# --- issue 16: Chvatal-Gomory cuts on neighbourhoods, the cutting-plane bound ---------------


def _all_subsets(m: int) -> np.ndarray:
    return ((np.arange(2**m)[:, None] >> np.arange(m)) & 1).astype(np.int64)


def _reduced_instance(sub: np.ndarray, k: int):
    """The model the ILP solves: forced vertices fixed, residual demands, free columns."""
    local = _LocalGraph.from_adjacency(sp.csr_matrix(sub.astype(float)))
    forced, residual = forced_vertices(local, k)
    return local, forced, residual


def _residual_problems(dense: np.ndarray):
    """Per coverable cover number of ``dense`` with demand left after the forced vertices:
    ``(k, sub, local, forced, residual, rows, columns)``, the rows still demanding and the
    free columns of the model the ILP's bounds work on."""
    for k, sub, _, _ in _coverable_instances(dense, (1, 2, 3)):
        local, forced, residual = _reduced_instance(sub, k)
        rows, columns = np.flatnonzero(residual > 0), np.flatnonzero(~forced)
        if rows.size:
            yield k, sub, local, forced, residual, rows, columns


@pytest.mark.parametrize("seed", range(12))
def test_neighbourhood_cuts_are_the_rounded_row_sums_and_hold_for_every_solution(seed) -> None:
    rng = np.random.default_rng(300 + seed)
    dense = _random_dense(rng, int(rng.integers(6, 12)), rng.uniform(0.3, 0.8))
    for k, sub, _, _ in _coverable_instances(dense, (1, 2, 3)):
        local, forced, residual = _reduced_instance(sub, k)
        free = ~forced
        rows = np.flatnonzero(residual > 0)
        if rows.size == 0:
            continue
        lp = solve_milp(
            np.ones(free.sum()),
            sp.csr_matrix(sub[np.ix_(rows, np.flatnonzero(free))]),
            residual[rows].astype(float),
            integer=False,
            solver="simplex",
        )
        x = np.zeros(sub.shape[0])
        x[free] = lp.x
        masked = np.where(residual > 0, residual, 0)
        set_start, set_rows, cut_start, columns, coef, rhs = keyframe_kernels.neighbourhood_cuts(
            local.indptr, local.indices, x, masked.astype(np.int64), free, 64, 3
        )
        # Every feasible solution of Eq. (2) that contains the forced vertices (brute force).
        subsets = _all_subsets(sub.shape[0])
        feasible = subsets[((subsets @ sub) >= k).all(axis=1) & (subsets[:, forced] == 1).all(1)]
        for i in range(rhs.size):
            members = set_rows[set_start[i] : set_start[i + 1]]
            cut = np.zeros(sub.shape[0], dtype=np.int64)
            cut[columns[cut_start[i] : cut_start[i + 1]]] = coef[cut_start[i] : cut_start[i + 1]]
            # Recomputed from the rows: ceil(c_j / t), except <= k - 1 common neighbours at 1.
            t = members.size - 1
            c = sub[members].sum(axis=0) * free
            expected = -(-c // t)
            lowered = np.flatnonzero((cut != expected) & (c == members.size))
            assert np.array_equal(np.delete(cut, lowered), np.delete(expected, lowered))
            assert np.all(cut[lowered] == 1) and lowered.size <= k - 1
            assert rhs[i] == -(-(residual[members].sum() - lowered.size) // t)
            assert cut @ x < rhs[i] - 1e-6  # violated by the LP solution
            assert np.all(feasible @ cut >= rhs[i])  # and valid for every integer one


def _lp_with_neighbourhood_cuts(sub, local, residual, rows, columns):
    """The LP rows that :func:`keyframes.half_cut_rows` combines, solved by simplex: Eq. (2)'s
    rows and the neighbourhood cuts its solution violates (so rank-2 combinations occur), with
    each row's rows of Eq. (2); ``(model, rhs, x over columns, row_sets)``."""
    matrix = sp.csr_matrix(sub[np.ix_(rows, columns)].astype(float))
    demand = residual[rows].astype(float)
    lp = solve_milp(np.ones(columns.size), matrix, demand, integer=False, solver="simplex")
    free = np.zeros(sub.shape[0], dtype=bool)
    free[columns] = True
    x_vertex = np.zeros(sub.shape[0])
    x_vertex[columns] = lp.x
    _, cuts, cut_rhs, cut_sets = keyframes.neighbourhood_cut_rows(
        local, x_vertex, np.where(residual > 0, residual, 0), free
    )
    model = sp.vstack([matrix, cuts[:, columns]], format="csr")
    rhs = np.concatenate([demand, cut_rhs])
    row_sets = sp.csr_matrix(
        (np.ones(rows.size), rows, np.arange(rows.size + 1)), shape=(rows.size, sub.shape[0])
    )
    model_x = solve_milp(np.ones(columns.size), model, rhs, integer=False, solver="simplex").x
    return model, rhs, np.clip(model_x, 0.0, 1.0), sp.vstack([row_sets, cut_sets], format="csr")


def test_half_cuts_are_violated_and_hold_for_every_solution_of_their_rows() -> None:
    # Each {0, 1/2}-cut must hold for every 0/1 set that satisfies the rows of Eq. (2) it is
    # rounded from (brute force over all subsets of free columns): the decomposition bound puts
    # a cut into a region on that alone. And it must cut off the LP solution it came from.
    rng = np.random.default_rng(900)
    checked = 0
    for _ in range(40):
        dense = _random_dense(rng, int(rng.integers(7, 13)), rng.uniform(0.25, 0.7))
        for _k, sub, local, _forced, residual, rows, columns in _residual_problems(dense):
            model, rhs, x, row_sets = _lp_with_neighbourhood_cuts(
                sub, local, residual, rows, columns
            )
            keys, cuts, cut_rhs, sets = keyframes.half_cut_rows(model, rhs, x, row_sets, columns)
            assert cuts.shape == (len(keys), columns.size) and sets.shape[0] == len(keys)
            subsets = _all_subsets(columns.size)
            covered = subsets @ sub[np.ix_(columns, np.arange(sub.shape[0]))]
            for i in range(len(keys)):
                cut = cuts[i].toarray().ravel()
                assert np.all(cut == np.rint(cut)) and np.all(cut >= 0)
                assert cut @ x < cut_rhs[i] - 1e-6
                own = sets[i].indices
                assert np.isin(own, rows).all()
                satisfying = (covered[:, own] >= residual[own]).all(axis=1)
                assert np.all(subsets[satisfying] @ cut >= cut_rhs[i] - 1e-9)
                checked += 1
    assert checked >= 20  # the random graphs do produce cuts to check


@pytest.mark.parametrize("seed", range(6))
def test_half_cut_sets_have_odd_parity_and_weight_below_one(seed: int) -> None:
    # The kernel's claim, recomputed from its inputs: every set it returns combines to an odd
    # right side with slack plus odd-column weight below 1 (the cut's violation is half of
    # 1 less that), and its rows are distinct and sorted.
    rng = np.random.default_rng(950 + seed)
    m, c = 60, 40
    odd = sp.random(m, c, density=0.08, random_state=seed, format="csr")
    odd.data[:] = 1.0
    by_column = odd.tocsc()
    weight = rng.uniform(0.0, 0.5, c) * (rng.random(c) < 0.7)
    slack = rng.uniform(0.0, 0.3, m) * (rng.random(m) < 0.5)
    parity = rng.integers(0, 2, m)
    set_start, set_rows = keyframe_kernels.half_cut_sets(
        odd.indptr.astype(np.int64), odd.indices.astype(np.int64),
        by_column.indptr.astype(np.int64), by_column.indices.astype(np.int64),
        weight, slack, parity.astype(np.int64), 10, 3,
    )  # fmt: skip
    assert set_start.size > 1
    dense = odd.toarray().astype(np.int64)
    for a, b in zip(set_start[:-1], set_start[1:], strict=True):
        members = set_rows[a:b]
        assert 1 <= members.size <= 10 and np.all(np.diff(members) > 0)
        odd_columns = dense[members].sum(axis=0) % 2 == 1
        assert parity[members].sum() % 2 == 1
        assert slack[members].sum() + weight[odd_columns].sum() < 1.0


def test_half_cuts_prove_total_domination_of_an_odd_cycle_where_neighbourhood_cuts_do_not() -> None:
    # C_7, k = 1: each image sees its two neighbours, so the rows x_{i-1} + x_{i+1} >= 1 form
    # an odd cycle and the LP is 7/2 at x = 1/2. No neighbourhood cut is violated there, but
    # half the sum of all seven rows, rounded up, is x(V) >= 4 (the optimum: 4 images).
    n = 7
    dense = np.zeros((n, n), dtype=np.int64)
    for i in range(n):
        dense[i, (i + 1) % n] = dense[(i + 1) % n, i] = 1
    local, forced, residual = _reduced_instance(dense, 1)
    rows, columns = np.flatnonzero(residual > 0), np.flatnonzero(~forced)
    assert rows.size == n and columns.size == n
    set_start, *_ = keyframe_kernels.neighbourhood_cuts(
        local.indptr, local.indices, np.full(n, 0.5), residual.astype(np.int64),
        np.ones(n, dtype=bool), 64, 3,
    )  # fmt: skip
    assert set_start.size == 1  # no neighbourhood cut
    result = cutting_plane_bound(local, rows, columns, residual, time_limit=None)
    assert result.bound == pytest.approx(4.0, abs=1e-6)
    subsets = _all_subsets(n)
    assert min(s.sum() for s in subsets if ((s @ dense) >= 1).all()) == 4


@pytest.mark.parametrize("k", [1, 2, 3])
def test_cutting_plane_bound_proves_k_plus_one_per_clique(k: int) -> None:
    # Disjoint cliques K_s: each needs k + 1 images (an image does not see itself), while the
    # LP relaxation of Eq. (2) is k s / (s - 1) per clique: the gap the zero diagonal makes.
    s, cliques = 9, 4
    dense = np.zeros((s * cliques, s * cliques), dtype=np.int64)
    for c in range(cliques):
        dense[c * s : (c + 1) * s, c * s : (c + 1) * s] = 1 - np.eye(s, dtype=np.int64)
    local, forced, residual = _reduced_instance(dense, k)
    rows = np.flatnonzero(residual > 0)
    columns = np.flatnonzero(~forced)
    lp = solve_milp(
        np.ones(columns.size),
        sp.csr_matrix(dense[np.ix_(rows, columns)]),
        residual[rows].astype(float),
        integer=False,
        solver="simplex",
    )
    assert lp.objective == pytest.approx(cliques * k * s / (s - 1))
    result = cutting_plane_bound(local, rows, columns, residual, time_limit=None)
    assert result.bound == pytest.approx(cliques * (k + 1), abs=1e-5)
    assert result.rounds >= 2 and result.cuts.shape[0] >= cliques


_LATE_ROUNDS = 6


@pytest.fixture(scope="module")
def late_round_problem() -> tuple[_LocalGraph, np.ndarray, np.ndarray, np.ndarray, list[float]]:
    """A 600-vertex geometric graph (k = 1) and the bounds of its first _LATE_ROUNDS rounds,
    each from a run without a time limit stopped after that many rounds."""
    n = 600
    adjacency = _csr(_geometric_graph(n, 12, seed=1), n)
    keep = np.flatnonzero(~uncoverable_vertices(adjacency, 1))
    local = _LocalGraph.from_adjacency(induced_subgraph(adjacency, keep))
    forced, residual = forced_vertices(local, 1)
    rows, columns = np.flatnonzero(residual > 0), np.flatnonzero(~forced)
    bounds = []
    for r in range(1, _LATE_ROUNDS + 1):
        result = cutting_plane_bound(local, rows, columns, residual, time_limit=None, max_rounds=r)
        assert result.rounds == r  # no round stopped early
        bounds.append(result.bound)
    return local, rows, columns, residual, bounds


@pytest.mark.parametrize("late_min_gain", [0.5, 4.0, math.inf])
def test_cutting_plane_rounds_past_the_time_limit_need_a_large_gain_before(
    late_min_gain: float, late_round_problem, monkeypatch: pytest.MonkeyPatch
) -> None:
    # With the time limit already spent, a round runs only in the late time limit, and only
    # while the round before gained at least _CUTTING_PLANE_LATE_MIN_GAIN (the first round
    # counts as a large gain). The rounds' bounds come from runs without a limit.
    local, rows, columns, residual, bounds = late_round_problem
    gains = np.diff(bounds)
    assert gains[0] >= 4.0 > gains[1] >= 0.5 > gains[2]  # each threshold stops at another round
    monkeypatch.setattr(keyframes, "_CUTTING_PLANE_LATE_MIN_GAIN", late_min_gain)
    late = cutting_plane_bound(
        local,
        rows,
        columns,
        residual,
        time_limit=1e-9,
        late_time_limit=600.0,
        max_rounds=_LATE_ROUNDS,
    )
    below = [r for r in range(2, _LATE_ROUNDS + 1) if gains[r - 2] < late_min_gain]
    assert late.rounds == below[0]
    assert late.bound == pytest.approx(bounds[below[0] - 1], abs=1e-6)


@pytest.mark.parametrize("seed", range(8))
def test_cutting_plane_bound_is_a_bound_and_at_least_the_lp(seed: int) -> None:
    rng = np.random.default_rng(400 + seed)
    dense = _random_dense(rng, int(rng.integers(7, 13)), rng.uniform(0.3, 0.7))
    for k, sub, local, forced, residual, rows, columns in _residual_problems(dense):
        result = cutting_plane_bound(local, rows, columns, residual, time_limit=None)
        lp = solve_milp(
            np.ones(columns.size),
            sp.csr_matrix(sub[np.ix_(rows, columns)]),
            residual[rows].astype(float),
            integer=False,
            solver="simplex",
        )
        optimum = brute_force(sub, k)[0]
        assert lp.objective - 1e-6 <= result.bound <= optimum - forced.sum() + 1e-6


def _clustered_graph(clusters: int, size: int, links: int, seed: int) -> sp.csr_matrix:
    """Tourist-spot-like clusters: near-cliques (each pair linked with probability 0.85) with
    ``links`` random edges between consecutive clusters, a chain along a street."""
    rng = np.random.default_rng(seed)
    n = clusters * size
    pairs = []
    for c in range(clusters):
        inside = np.array(list(itertools.combinations(range(c * size, (c + 1) * size), 2)))
        pairs.append(inside[rng.random(len(inside)) < 0.85])
        if c + 1 < clusters:
            left = rng.integers(c * size, (c + 1) * size, links)
            right = rng.integers((c + 1) * size, (c + 2) * size, links)
            pairs.append(np.stack([left, right], 1))
    return _csr(np.unique(np.sort(np.concatenate(pairs), axis=1), axis=0), n)


@pytest.mark.parametrize("k", [1, 2])
def test_ilp_bound_on_clustered_graphs_beats_the_lp_relaxation(k: int) -> None:
    # Issue 16: on clustered (city-like) graphs the ILP's bound was barely above the LP bound
    # within the time limit (here, before: 96 vs bound 94 at k = 1, 170 vs 161 at k = 2 in
    # 8 s); the cutting planes prove about k + 1 per cluster and close the gap.
    adjacency = _clustered_graph(clusters=60, size=20, links=6, seed=k)
    n = adjacency.shape[0]
    graph = graph_from_similarity(adjacency, [f"v{i}" for i in range(n)], threshold=None)
    result = select_keyframes(graph, cover_number=k, method="ilp", connect=False, time_limit=8.0)
    lp = solve_milp(np.ones(n), sp.csr_matrix(adjacency), np.full(n, float(k)), integer=False)
    greedy = select_keyframes(graph, cover_number=k, method="greedy", connect=False)
    assert result.lower_bound >= math.ceil(lp.objective - 1e-6) + 20
    assert result.size - result.lower_bound <= 1
    assert np.all(adjacency[:, [int(i[1:]) for i in result.selected]].sum(axis=1) >= k)
    assert result.size <= greedy.size


# --- issue 16: the decomposition bound, the search in windows -------------------------------


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("seed", range(12))
def test_decomposition_bound_is_a_bound_and_at_least_the_cuts(
    seed: int, workers: int, monkeypatch
) -> None:
    # Regions of at most 4 rows, so that cuts span regions (and are dualized) and columns'
    # costs are split among several regions.
    monkeypatch.setattr(keyframes, "_MICRO_REGION_VERTICES", 2)
    rng = np.random.default_rng(500 + seed)
    dense = _random_dense(rng, int(rng.integers(7, 13)), rng.uniform(0.3, 0.7))
    for k, sub, local, forced, residual, rows, columns in _residual_problems(dense):
        certificate = cutting_plane_bound(local, rows, columns, residual, time_limit=None)
        bound = decomposition_bound(
            local,
            rows,
            columns,
            certificate,
            residual[rows].astype(float),
            time_limit=None,
            region_max_rows=4,
            workers=workers,
        )
        optimum = brute_force(sub, k)[0]
        assert certificate.bound - 1e-6 <= bound <= optimum - forced.sum() + 1e-6


def test_decomposition_bound_proves_the_optimum_of_separate_regions() -> None:
    # Copies of a small graph whose LP bound is below its optimum, side by side: each copy is
    # a region of its own, solved exactly, so the bound is the optimum. The certificate is the
    # LP alone (one round): with the {0, 1/2}-cuts the cutting planes close the gap of every
    # small random graph tried (400 of 8-12 vertices).
    rng = np.random.default_rng(600)
    for _ in range(400):
        dense = _random_dense(rng, int(rng.integers(8, 13)), rng.uniform(0.15, 0.6))
        found = None
        for k, sub, local, forced, residual, rows, columns in _residual_problems(dense):
            single = cutting_plane_bound(
                local, rows, columns, residual, time_limit=None, max_rounds=1
            )
            optimum = brute_force(sub, k)[0] - int(forced.sum())
            if math.ceil(single.bound - 1e-6) < optimum:
                found = k, sub, optimum
                break
        if found is not None:
            break
    else:
        raise AssertionError("no graph with a cutting-plane bound below its optimum")
    k, sub, optimum = found
    copies = sp.block_diag([sp.csr_matrix(sub.astype(float))] * 3, format="csr")
    local, forced, residual = _reduced_instance(copies.toarray().astype(np.int64), k)
    rows, columns = np.flatnonzero(residual > 0), np.flatnonzero(~forced)
    certificate = cutting_plane_bound(local, rows, columns, residual, time_limit=None, max_rounds=1)
    for workers in (1, 2):  # on two threads the regions are solved two at a time
        bound = decomposition_bound(
            local,
            rows,
            columns,
            certificate,
            residual[rows].astype(float),
            time_limit=None,
            workers=workers,
        )
        assert certificate.bound < 3 * optimum - 1
        assert bound == pytest.approx(3 * optimum, abs=1e-4)


@pytest.mark.parametrize("k", [1, 2])
def test_fixed_vertices_keep_their_value_in_the_search(k: int) -> None:
    n = 800
    adjacency = _csr(_geometric_graph(n, 25, seed=20 + k), n)
    keep = np.flatnonzero(~uncoverable_vertices(adjacency, k))
    local = _LocalGraph.from_adjacency(induced_subgraph(adjacency, keep))
    start = greedy_dominating_set(local.indptr, local.indices, k, prune=True)
    fixed = np.random.default_rng(k).random(local.n) < 0.3
    for found in (
        local_search_dominating_set(
            local.indptr,
            local.indices,
            k,
            start,
            fixed=fixed,
            time_budget=math.inf,
            max_steps=20 * local.n,
        ),
        search_in_windows(local.indptr, local.indices, k, start, fixed=fixed, time_budget=0.5),
    ):
        assert np.array_equal(found[fixed], start[fixed])  # selected stay, unselected stay out
        assert np.all(local.adjacency @ found >= k)
        assert found.sum() < start.sum()


@pytest.mark.parametrize("seed", range(12))
def test_search_in_windows_reaches_the_brute_force_optimum(seed: int) -> None:
    rng = np.random.default_rng(700 + seed)
    dense = _random_dense(rng, int(rng.integers(6, 13)), rng.uniform(0.2, 0.6))
    for k, sub, indptr, indices in _coverable_instances(dense, (1, 2, 3)):
        local = _LocalGraph.from_adjacency(sp.csr_matrix(sub.astype(float)))
        forced, _ = forced_vertices(local, k)
        start = greedy_dominating_set(indptr, indices, k)
        found = search_in_windows(indptr, indices, k, start, fixed=forced, time_budget=0.1)
        assert (sub[:, found].sum(axis=1) >= k).all()
        assert not (forced & ~found).any()
        assert found.sum() == brute_force(sub, k)[0]


def _two_component_instance(k: int):
    """Two geometric graphs side by side: ``(graph, greedy set, mask of the vertices outside
    the first component)``; the search thread works on the first, everything else fixed."""
    n = 700
    pairs = np.concatenate([_geometric_graph(n, 25, seed=30), _geometric_graph(n, 25, seed=31) + n])
    adjacency = _csr(pairs, 2 * n)
    keep = np.flatnonzero(~uncoverable_vertices(adjacency, k))
    local = _LocalGraph.from_adjacency(induced_subgraph(adjacency, keep))
    start = greedy_dominating_set(local.indptr, local.indices, k, prune=True)
    return local, start, local.component != local.component[0]


@pytest.mark.parametrize("k", [1, 2])
def test_window_search_thread_searches_its_component_until_its_deadline(k: int) -> None:
    local, start, outside = _two_component_instance(k)
    started = time.perf_counter()
    with keyframes._WindowSearchThread(
        local, k, start, fixed=outside, deadline=started + 0.5, should_stop=lambda: False
    ) as search:
        found = search.finish(stop=False)
    elapsed = time.perf_counter() - started
    assert 0.45 <= elapsed <= 1.5
    assert np.array_equal(found[outside], start[outside])
    assert np.all(local.adjacency @ found >= k)
    assert found[~outside].sum() < start[~outside].sum()


def test_window_search_thread_hands_over_its_search_of_the_whole_component_first() -> None:
    # The bound work decides between HiGHS and the decomposition on the set the search before
    # the ILP left; on two cores that search runs on the thread, and the decision waits for it
    # (not for the windows after it).
    local, start, outside = _two_component_instance(2)
    deadline_s = 20.0
    started = time.perf_counter()
    with keyframes._WindowSearchThread(
        local, 2, start, fixed=outside, deadline=started + deadline_s, should_stop=lambda: False
    ) as search:
        searched = search.component_searched()
        waited = time.perf_counter() - started
        assert search._thread.is_alive()  # the windows go on
    assert waited <= keyframes._SEARCH_TIME_SHARE * deadline_s + 0.5
    assert np.array_equal(searched[outside], start[outside])
    assert np.all(local.adjacency @ searched >= 2)
    assert searched[~outside].sum() < start[~outside].sum()


def test_window_search_thread_stops_on_request_and_on_should_stop() -> None:
    local, start, outside = _two_component_instance(2)
    for stop_now, should_stop in ((True, lambda: False), (False, lambda: True)):
        started = time.perf_counter()
        search = keyframes._WindowSearchThread(
            local, 2, start, fixed=outside, deadline=started + 30.0, should_stop=should_stop
        )
        time.sleep(0.2)
        found = search.finish(stop=stop_now)
        assert time.perf_counter() - started < 2.0
        assert np.all(local.adjacency @ found >= 2)
        assert found.sum() <= start.sum()
    # Leaving the block stops the thread too (an exception in the bound work must not leave
    # it searching to its deadline).
    started = time.perf_counter()
    with (
        pytest.raises(KeyError),
        keyframes._WindowSearchThread(
            local, 2, start, fixed=outside, deadline=started + 30.0, should_stop=lambda: False
        ) as search,
    ):
        raise KeyError("bound work failed")
    assert time.perf_counter() - started < 2.0
    assert not search._thread.is_alive()


def test_window_search_thread_raises_its_error_in_the_caller() -> None:
    local, start, outside = _two_component_instance(2)
    infeasible = np.zeros_like(start)
    search = keyframes._WindowSearchThread(
        local,
        2,
        infeasible,
        fixed=outside,
        deadline=time.perf_counter() + 5.0,
        should_stop=lambda: False,
    )
    with pytest.raises(ValueError, match="feasible"):
        search.finish(stop=False)


def test_the_search_and_cut_kernels_release_the_gil() -> None:
    # The search thread and the bound work share the process: the compiled search (and the
    # cut separation, between HiGHS's LPs) must not hold the GIL, or the two take turns.
    for kernel in (keyframe_kernels.local_search_steps, keyframe_kernels.neighbourhood_cuts):
        assert kernel.targetoptions.get("nogil") is True
