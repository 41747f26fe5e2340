"""`slimloc warm-up` compiles the greedy kernels (and the ILP's search and cut separation) into
numba's cache, so that a fresh process (a job in a new container) loads them instead of
compiling (issue 12: first job <= 3 s; issue 16: no compile inside an ILP's time limit)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from tests.backends import REPO_ROOT

# In a fresh process: keyframe selections (greedy, connected; ILP), the cut separation and a
# point cover on inputs unlike the warm-up's, then every numba kernel's cache statistics and
# the seconds it took.
_FIRST_CALLS = """
import json, time
import numpy as np, scipy.sparse as sp
started = time.perf_counter()
from app.core import keyframe_kernels, pointcover
from app.core.graph import SimilarityGraph
from app.core.keyframes import select_keyframes
from app.core.pointcover import min_point_cover
rng = np.random.default_rng(7)
n = 40
upper = sp.triu(sp.random(n, n, density=0.15, random_state=7, format="csr"), k=1)
ring = sp.coo_matrix((np.ones(n), (np.arange(n), (np.arange(n) + 1) % n)), shape=(n, n))
adjacency = (upper + upper.T + ring + ring.T).tocsr()
adjacency.data[:] = 0.4
graph = SimilarityGraph(ids=tuple(f"photo-{i}" for i in range(n)), adjacency=adjacency)
select_keyframes(graph, cover_number=2, method="greedy", connect=True)
select_keyframes(graph, cover_number=1, method="ilp", connect=False, time_limit=5.0)
keyframe_kernels.neighbourhood_cuts(
    graph.adjacency.indptr.astype(np.int64), graph.adjacency.indices.astype(np.int64),
    np.full(n, 0.3), np.ones(n, dtype=np.int64), np.ones(n, dtype=bool), 16, 3,
)
by_column = graph.adjacency.tocsc()
keyframe_kernels.half_cut_sets(
    graph.adjacency.indptr.astype(np.int64), graph.adjacency.indices.astype(np.int64),
    by_column.indptr.astype(np.int64), by_column.indices.astype(np.int64),
    np.full(n, 0.3), np.full(n, 0.1), np.ones(n, dtype=np.int64), 12, 3,
)
visibility = sp.csr_matrix((rng.random((30, 200)) < 0.2).astype(np.float64))
min_point_cover(visibility, min_points=4, method="greedy", weights="visibility")
seconds = time.perf_counter() - started
hits = misses = 0
for module in (keyframe_kernels, pointcover):
    for value in vars(module).values():
        stats = getattr(value, "stats", None)
        if stats is not None and hasattr(stats, "cache_hits"):
            hits += sum(stats.cache_hits.values())
            misses += sum(stats.cache_misses.values())
print(json.dumps({"hits": hits, "misses": misses, "seconds": seconds}))
"""


def _run(args: list[str], cache: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    return subprocess.run(
        [sys.executable, *args], cwd=REPO_ROOT, env=env, capture_output=True, text=True,
        timeout=600, check=True,
    )  # fmt: skip


def test_warm_up_leaves_nothing_for_a_fresh_process_to_compile(tmp_path: Path) -> None:
    cache = tmp_path / "numba-cache"
    warm_up = _run(["-m", "app.cli", "warm-up"], cache)
    assert "numba kernels ready" in warm_up.stdout and str(cache) in warm_up.stdout
    assert any(cache.rglob("*.nbi")), "nothing written to NUMBA_CACHE_DIR"

    first = json.loads(_run(["-c", _FIRST_CALLS], cache).stdout.splitlines()[-1])
    assert first["misses"] == 0 and first["hits"] > 0, first
    assert first["seconds"] < 3.0, first  # imports included; compiling took tens of seconds
