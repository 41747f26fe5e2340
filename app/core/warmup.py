"""Compile (or load from numba's cache) the numba kernels before the first job or query needs them.

The keyframe and point-cover kernels, and the image-image matcher of ``POST /localize``
(:func:`app.core.verify.match_in_cells`), are numba functions with ``cache=True``: compiled on
their first call with a given signature (tens of seconds for the keyframe greedy and its
connecting step together), then loaded from the cache (``NUMBA_CACHE_DIR``, else
``__pycache__`` beside the sources) in a fraction of a second by later processes.
:func:`warm_up_kernels` makes those first calls on tiny inputs of the types real calls use
(the wrappers convert every input to them: int64 CSR arrays for the keyframe kernels, scipy's
int32 indices for the point-cover ones), so that no job pays for compilation: ``slimloc
warm-up`` runs it at image build (the cache is baked into the image), and every worker's
forkserver runs it before the first job process is forked from it.
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp


def _ring_with_chords(n: int) -> sp.csr_matrix:
    """A connected, symmetric graph of ``n`` vertices: a ring and every third chord."""
    rows = np.concatenate([np.arange(n), np.arange(0, n, 3)])
    cols = np.concatenate([(np.arange(n) + 1) % n, (np.arange(0, n, 3) + n // 2) % n])
    upper = sp.coo_matrix((np.ones(rows.size), (rows, cols)), shape=(n, n))
    adjacency = (upper + upper.T).tocsr()
    adjacency.data[:] = 0.5
    adjacency.sort_indices()
    return adjacency


def warm_up_kernels() -> dict[str, float]:
    """Run the greedy keyframe selection (with its connecting step, Havlena et al. Algorithm 1),
    the ILP's local search and cut separation, the greedy point cover (Li et al.) and the
    image-image matcher of place recognition once on tiny inputs; returns seconds per part."""
    from app.core import keyframe_kernels
    from app.core.graph import SimilarityGraph
    from app.core.keyframes import local_search_dominating_set, select_keyframes
    from app.core.pointcover import min_point_cover

    timings: dict[str, float] = {}
    started = time.perf_counter()
    adjacency = _ring_with_chords(24)
    graph = SimilarityGraph(ids=tuple(f"image-{i}" for i in range(24)), adjacency=adjacency)
    for cover_number in (1, 2):
        select_keyframes(graph, cover_number=cover_number, method="greedy", connect=True)
    timings["keyframes"] = time.perf_counter() - started

    # The ILP's local search, and the separation of its cutting planes, which only components
    # of >= 1000 columns reach: a 60 s call would otherwise spend the compile in its limit.
    started = time.perf_counter()
    select_keyframes(graph, cover_number=2, method="ilp", connect=False, time_limit=10.0)
    indptr = adjacency.indptr.astype(np.int64)
    indices = adjacency.indices.astype(np.int64)
    n = indptr.size - 1
    # The search's kernels, called directly: at k = 2 the ring's vertices of degree 2 force
    # every vertex, and a search with nothing free returns before its kernels run.
    local_search_dominating_set(
        indptr, indices, 1, np.ones(n, dtype=bool), time_budget=math.inf, max_steps=1000
    )
    keyframe_kernels.neighbourhood_cuts(
        indptr, indices, np.full(n, 0.5), np.full(n, 2, dtype=np.int64), np.ones(n, bool), 8, 2
    )
    by_column = adjacency.tocsc()
    keyframe_kernels.half_cut_sets(
        indptr,
        indices,
        by_column.indptr.astype(np.int64),
        by_column.indices.astype(np.int64),
        np.full(n, 0.5),
        np.zeros(n),
        np.ones(n, dtype=np.int64),
        8,
        2,
    )
    timings["keyframes_ilp"] = time.perf_counter() - started

    started = time.perf_counter()
    rng = np.random.default_rng(0)
    visibility = sp.csr_matrix((rng.random((12, 60)) < 0.4).astype(np.float64))
    for weights in ("uniform", "visibility"):
        min_point_cover(visibility, min_points=3, method="greedy", weights=weights)
    timings["points"] = time.perf_counter() - started

    started = time.perf_counter()
    from app.core.verify import match_in_cells

    descriptors = rng.random((40, 128)).astype(np.float32)
    cells = rng.integers(0, 4, 40)
    match_in_cells(descriptors, cells, descriptors[::-1].copy(), cells[::-1].copy(), ratio=0.8)
    timings["localization"] = time.perf_counter() - started
    return timings
