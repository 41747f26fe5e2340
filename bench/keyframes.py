"""Benchmark of keyframe selection (issue 2): greedy, ILP, exact CDS against two baselines.

Graphs: co-visibility graphs of synthetic street scenes (``bench/street_scene.py``: cameras
clustered along streets, an edge when two cameras share >= ``--min-shared`` points) and, when the
shared photo sets are present, the retrieval similarity graph of a database built from them
(``app.core.database.build_database``, one place per set) at a few thresholds.

Baselines on the same pre-processed instance: ``multiset_multicover`` (C++ greedy multicover,
sets = open neighbourhoods, demand k) and plain HiGHS on Eq. (2) (no reductions, no warm start,
no decomposition, same time limit). Times are CPU seconds of this process (``time.process_time``;
every solver here is single-threaded), which the load of a shared machine disturbs far less than
wall-clock time. The greedy is timed two ways: its dominating set alone (the compiled kernel
plus pruning, on the pre-processed CSR arrays), against ``multiset_multicover``'s ``cover(k)``
alone (its instance build in its own column), both the best of ``--repeats`` batches of N
calls, each batch lasting >= 0.2 s, measured in interleaved rounds (one batch of each per round,
``bench/timing.py``) so that a noisy spell of the shared machine falls on both sides; and
``select_keyframes(method="greedy")`` as a whole (pre-processing, DS, bound, connection).

    .venv/bin/python bench/keyframes.py                      # the full table (about 30 min)
    .venv/bin/python bench/keyframes.py --sizes 1000 --k 1   # a quick look

``--city-seeds 0,1,2`` (issue 16) runs only the hard class instead: the city scenes of
``../shared/generators/city_scene.py`` (``city(6000, 1_900_000, seed=S, extent=800,
view_range=45)``, edges ``covisibility_graph(V, 30)``), plain HiGHS and ``select_keyframes(
method="ilp", connect=False)`` side by side at ``--time-limit`` (60 s), cover numbers ``--k``
(use ``--k 1,2``): about 2.2 min per seed and cover number, plus ~25 s per scene to generate;
``--no-plain`` leaves plain HiGHS out, to compare two versions of slimloc run one after the
other (a worktree of the older commit, ``.cache`` linked to this one's).
With ``--decomposition-limits 15,300`` it prints instead the decomposition bound of each scene's
biggest component when its regions (``--region-rows``, 400) get those seconds in all, solved
on ``--region-threads`` threads (1; the ILP uses two where it has two cores): what solving the
regions further would prove.
"""

from __future__ import annotations

import argparse
import datetime
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import highspy
import numba
import numpy as np
import scipy
import scipy.sparse as sp

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from app.core.graph import (  # noqa: E402
    SimilarityGraph,
    covisibility_graph,
    graph_from_similarity,
    induced_subgraph,
    uncoverable_vertices,
)
from app.core.keyframes import (  # noqa: E402
    _REGION_MAX_ROWS,
    _LocalGraph,
    _region_of_rows,
    cutting_plane_bound,
    decomposition_bound,
    forced_vertices,
    greedy_connect,
    greedy_dominating_set,
    select_keyframes,
)
from app.core.milp import solve_milp  # noqa: E402
from app.core.warmup import warm_up_kernels  # noqa: E402
from bench.street_scene import CAMERAS_PER_METRE, street_scene  # noqa: E402
from bench.timing import best_of, interleaved_best_of  # noqa: E402

CACHE = REPO / ".cache" / "bench"
SHARED = REPO.parent / "shared" / "datasets"
REAL_SETS = (
    "lund_door",
    "sacre_coeur",
    "sceaux_castle",
    "strecha_castle_P30",
    "strecha_fountain_P11",
)


def street_graph(
    n_images: int, min_shared: int, seed: int, cameras_per_metre: float = CAMERAS_PER_METRE
) -> SimilarityGraph:
    points = 50 * n_images if n_images <= 10_000 else 15 * n_images
    density = "" if cameras_per_metre == CAMERAS_PER_METRE else f"_{cameras_per_metre:g}cpm"
    path = CACHE / f"street_{n_images}_{points}_{min_shared}_{seed}{density}.npz"
    if path.exists():
        adjacency = sp.load_npz(path)
    else:
        scene = street_scene(n_images, points, seed=seed, cameras_per_metre=cameras_per_metre)
        adjacency = covisibility_graph(scene.visibility, min_shared=min_shared)
        CACHE.mkdir(parents=True, exist_ok=True)
        sp.save_npz(path, adjacency)
    ids = [str(i) for i in range(adjacency.shape[0])]
    return graph_from_similarity(adjacency, ids, threshold=None, source=f"street {n_images}")


def real_graphs(thresholds: list[float]) -> list[tuple[str, SimilarityGraph]]:
    try:
        from app.core.database import IndexConfig, LocalizationDatabase, build_database
    except ImportError:
        print("# app.core.database.build_database is absent: no real image graphs")
        return []
    folders = [SHARED / name / "images" for name in REAL_SETS]
    if not all(folder.is_dir() for folder in folders):
        print("# ../shared/datasets is absent: no real image graphs")
        return []
    output = CACHE / "shared_database"
    if not output.exists():
        CACHE.mkdir(parents=True, exist_ok=True)
        config = IndexConfig(vocab_size=4000, max_features=2048, max_size=800)
        build_database(folders, output, locations=list(REAL_SETS), config=config)
    database = LocalizationDatabase.open(output)
    graphs = []
    for threshold in thresholds:
        graph = database.similarity_graph(threshold=threshold)
        graphs.append((f"shared photos >= {threshold:g}", graph))
    return graphs


def city_graph(seed: int) -> SimilarityGraph:
    """The hard class of issue 16, generated by ``../shared/generators/city_scene.py``."""
    path = CACHE / f"city_6000_1900000_800_45_30_{seed}.npz"
    if path.exists():
        adjacency = sp.load_npz(path)
    else:
        generators = REPO.parent / "shared" / "generators"
        if not (generators / "city_scene.py").is_file():
            raise SystemExit(f"# {generators}/city_scene.py is absent: no city scenes")
        sys.path.insert(0, str(generators))
        from city_scene import city
        from city_scene import covisibility_graph as city_covisibility

        visibility = city(6000, 1_900_000, seed=seed, extent=800, view_range=45)
        edges = city_covisibility(visibility, 30)
        n = visibility.shape[0]
        upper = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
        adjacency = sp.csr_matrix(upper + upper.T)
        CACHE.mkdir(parents=True, exist_ok=True)
        sp.save_npz(path, adjacency)
    ids = [str(i) for i in range(adjacency.shape[0])]
    return graph_from_similarity(adjacency, ids, threshold=None, source=f"city seed {seed}")


def city_table(seeds: list[int], ks: list[int], time_limit: float, *, plain: bool = True) -> None:
    """Plain HiGHS against slimloc's ILP (no connection) on the city scenes, same limit;
    without ``plain``, slimloc's side alone (to compare two versions of it, run at each)."""
    print(
        "| seed | k | V | E | greedy | plain size | plain bound | plain gap | plain CPU s "
        "| slimloc size | slimloc bound | slimloc gap | slimloc CPU s (wall) | gap ratio |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in seeds:
        graph = city_graph(seed)
        for k in ks:
            keep = np.flatnonzero(~uncoverable_vertices(graph.adjacency, k))
            pruned = sp.csr_matrix(graph.adjacency[keep][:, keep])
            greedy = select_keyframes(graph, cover_number=k, method="greedy", connect=False)
            if plain:
                plain_size, plain_bound, plain_s = plain_highs(pruned, k, time_limit)
            started = time.process_time()
            ours = select_keyframes(
                graph, cover_number=k, method="ilp", connect=False, time_limit=time_limit
            )
            ours_s = time.process_time() - started
            ours_gap = gap(ours.size, ours.lower_bound)
            plain_columns, ratio = "| - | - | - | - ", "-"
            if plain:
                plain_gap = gap(plain_size, plain_bound)
                plain_columns = (
                    f"| {plain_size:.0f} | {plain_bound:.0f} | {plain_gap:.1%} | {plain_s:.1f} "
                )
                ratio = "nan"
                if plain_gap > 0:
                    # Three decimals can still round a miss down (0.5004 -> 0.500): say it.
                    ratio = f"{ours_gap / plain_gap:.3f}"
                    ratio += " (missed)" if ours_gap > 0.5 * plain_gap else ""
            print(
                f"| {seed} | {k} | {pruned.shape[0]} | {pruned.nnz // 2} | {greedy.size} "
                f"{plain_columns}| {ours.size} | {ours.lower_bound} | {ours_gap:.1%} "
                f"| {ours_s:.1f} ({ours.runtime_s:.1f}) | {ratio} |",
                flush=True,
            )


def decomposition_study(
    seeds: list[int],
    ks: list[int],
    limits: list[float],
    region_rows: list[int],
    region_threads: list[int],
) -> None:
    """The decomposition bound of each city scene's biggest component against the seconds its
    regions get (issue 16): how much of the regions' integrality a 60 s call leaves unproved.
    The cutting planes run first, as in the ILP (at most 60 s); bounds exclude the forced
    vertices, which the table lists."""
    print(
        "| seed | k | forced | cuts bound | region rows | regions | regions' limit s | threads "
        "| decomposition bound | its CPU s | gain |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in seeds:
        graph = city_graph(seed)
        for k in ks:
            keep = np.flatnonzero(~uncoverable_vertices(graph.adjacency, k))
            local = _LocalGraph.from_adjacency(induced_subgraph(graph.adjacency, keep))
            forced, residual = forced_vertices(local, k)
            biggest = max(local.component_vertices(), key=lambda vertices: vertices.size)
            rows = biggest[residual[biggest] > 0]
            columns = np.unique(local.adjacency[rows].indices)
            columns = columns[~forced[columns]]
            certificate = cutting_plane_bound(local, rows, columns, residual, time_limit=60.0)
            demand = residual[rows].astype(np.float64)
            cut_weight = np.maximum(certificate.cut_dual, 0.0) * certificate.rhs
            for max_rows in region_rows:
                region = _region_of_rows(local, rows, certificate.cut_sets, cut_weight, max_rows)
                for limit in limits:
                    for threads in region_threads:
                        started = time.process_time()
                        bound = decomposition_bound(
                            local,
                            rows,
                            columns,
                            certificate,
                            demand,
                            time_limit=limit,
                            region_max_rows=max_rows,
                            workers=threads,
                        )
                        spent = time.process_time() - started
                        print(
                            f"| {seed} | {k} | {int(forced[biggest].sum())} "
                            f"| {certificate.bound:.2f} | {max_rows} | {int(region.max()) + 1} "
                            f"| {limit:g} | {threads} | {bound:.2f} | {spent:.1f} "
                            f"| {bound - certificate.bound:+.2f} |",
                            flush=True,
                        )


def multicover_instance(adjacency: sp.csr_matrix) -> tuple[object, float]:
    """multiset_multicover's instance (sets = open neighbourhoods) and its CPU s to build."""
    import multiset_multicover

    started = time.process_time()
    instance = multiset_multicover.GreedyCoverInstance(adjacency.shape[0])
    for v in range(adjacency.shape[0]):
        instance.add_multiset(
            adjacency.indices[adjacency.indptr[v] : adjacency.indptr[v + 1]].tolist()
        )
    return instance, time.process_time() - started


def scan_vs_heap(graphs: list[tuple[str, SimilarityGraph]], ks: list[int], repeats: int) -> None:
    """The two ways the greedy finds its next pick, on the same pre-processed graphs: a scan over
    every key (``scan_max_vertices = n``) and the lazy heap (``= 0``), interleaved; the picks
    are the same. This is what ``keyframe_kernels.SCAN_MAX_VERTICES`` is chosen from."""
    from app.core import keyframe_kernels

    print("| graph | k | V | E | picks | scan s | heap s | heap / scan |")
    print("|---|---|---|---|---|---|---|---|")
    for name, graph in graphs:
        for k in ks:
            keep = np.flatnonzero(~uncoverable_vertices(graph.adjacency, k))
            local = _LocalGraph.from_adjacency(induced_subgraph(graph.adjacency, keep))
            indptr, indices = local.indptr, local.indices
            n = indptr.size - 1
            timed = interleaved_best_of(
                {
                    "scan": lambda: keyframe_kernels.greedy_cover_order(indptr, indices, k, n),  # noqa: B023
                    "heap": lambda: keyframe_kernels.greedy_cover_order(indptr, indices, k, 0),  # noqa: B023
                },
                repeats=repeats,
            )
            scan, heap = timed["scan"], timed["heap"]
            assert np.array_equal(scan.result, heap.result)
            print(
                f"| {name} | {k} | {n} | {indices.size // 2} | {scan.result.size} "
                f"| {seconds(scan.cpu)} | {seconds(heap.cpu)} | {heap.cpu / scan.cpu:.2f} |",
                flush=True,
            )


def jit_compile_seconds() -> float:
    """First-call seconds of the compiled greedy kernels (compile, or load from the cache)."""
    indptr, indices = np.array([0, 1, 2], dtype=np.int64), np.array([1, 0], dtype=np.int64)
    started = time.perf_counter()
    for prune in (False, True):
        greedy_dominating_set(indptr, indices, 1, prune=prune)
    greedy_connect(indptr, indices, np.ones(2, dtype=np.bool_))
    return time.perf_counter() - started


def plain_highs(adjacency: sp.csr_matrix, k: int, time_limit: float) -> tuple[float, float, float]:
    """Eq. (2) straight into HiGHS: (size, bound, CPU seconds)."""
    n = adjacency.shape[0]
    binary = sp.csr_matrix((np.ones(adjacency.nnz), adjacency.indices, adjacency.indptr), (n, n))
    started = time.process_time()
    solution = solve_milp(
        np.ones(n), binary, np.full(n, float(k)), time_limit=time_limit, mip_gap=1e-4
    )
    size = float(np.count_nonzero(solution.x > 0.5)) if solution.x is not None else float("nan")
    return size, float(np.ceil(solution.lower_bound - 1e-6)), time.process_time() - started


def mm_cells(size: int | None, cover_s: float | None, build_s: float | None, ds_s: float) -> str:
    if size is None or cover_s is None or build_s is None:
        return "- | - | - | -"
    return f"{size} | {seconds(cover_s)} | {build_s:.3f} | {cover_s / ds_s:.1f}x"


def seconds(value: float) -> str:
    """Three significant digits, so that microsecond timings stay readable."""
    return f"{value:.3g}"


def gap(size: float, bound: float) -> float:
    return (size - bound) / size if size else 0.0


def machine() -> str:
    model = "unknown CPU"
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            model = line.split(":", 1)[1].strip()
            break
    cores = subprocess.run(["nproc"], capture_output=True, text=True).stdout.strip()
    return f"{cores} cores, {model}"


def positive_list(kind: type) -> Callable[[str], list]:
    """An argparse type: comma-separated numbers of ``kind``, each > 0 (argparse names the
    option and exits 2 otherwise)."""

    def parse(text: str) -> list:
        try:
            values = [kind(part) for part in text.split(",")]
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected comma-separated {kind.__name__}s > 0, got {text!r}"
            ) from None
        if not all(value > 0 for value in values):
            raise argparse.ArgumentTypeError(f"every value must be > 0, got {text!r}")
        return values

    return parse


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1000,2000,6000,100000")
    parser.add_argument("--k", default="1,2,3")
    parser.add_argument("--min-shared", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--cameras-per-metre",
        type=float,
        default=CAMERAS_PER_METRE,
        help="street scene density: more cameras per metre of street, one big component",
    )
    parser.add_argument("--repeats", type=int, default=5, help="best of N timings")
    parser.add_argument(
        "--scan-vs-heap",
        action="store_true",
        help="only time the greedy's two ways to find a pick (scan, lazy heap) on the graphs",
    )
    parser.add_argument("--time-limit", type=float, default=60.0, help="ILP and plain HiGHS")
    parser.add_argument("--exact-time-limit", type=float, default=120.0)
    parser.add_argument("--exact-max-vertices", type=int, default=2500)
    parser.add_argument("--plain-max-vertices", type=int, default=10_000)
    parser.add_argument(
        "--mm-max-vertices", type=int, default=None, help="skip multiset_multicover above this"
    )
    parser.add_argument("--real-thresholds", default="0.1,0.2")
    parser.add_argument("--no-real", action="store_true")
    parser.add_argument(
        "--city-seeds",
        default="",
        help="only the hard city scenes of issue 16 with these seeds (e.g. 0,1,2)",
    )
    parser.add_argument(
        "--no-plain",
        action="store_true",
        help="with --city-seeds: slimloc's side alone, no plain HiGHS (half the time)",
    )
    parser.add_argument(
        "--decomposition-limits",
        type=positive_list(float),
        default=[],
        help="with --city-seeds: only the decomposition bound of each scene's biggest "
        "component, its regions given these seconds in all (e.g. 15,300)",
    )
    parser.add_argument(
        "--region-rows",
        type=positive_list(int),
        default=[_REGION_MAX_ROWS],
        help="with --decomposition-limits: the regions' most rows (e.g. 200,400)",
    )
    parser.add_argument(
        "--region-threads",
        type=positive_list(int),
        default=[1],
        help="with --decomposition-limits: threads solving the regions (e.g. 1,2)",
    )
    args = parser.parse_args()
    if args.city_seeds:
        print(
            f"# keyframe ILP on the city scenes (issue 16), "
            f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC"
        )
        print(
            f"# machine: {machine()}; Python {platform.python_version()}, numpy "
            f"{np.__version__}, scipy {scipy.__version__}, highspy "
            f"{highspy.HIGHS_VERSION_MAJOR}.{highspy.HIGHS_VERSION_MINOR}."
            f"{highspy.HIGHS_VERSION_PATCH}, numba {numba.__version__}"
        )
        print(
            f"# city(6000, 1_900_000, seed=S, extent=800, view_range=45), covisibility_graph(V, "
            f"30); time limit {args.time_limit:g} s each side; sizes after pre-processing; "
            "gap = (size - bound) / size; CPU s = time.process_time of this process; "
            "gap ratio = slimloc gap / plain gap (target <= 0.5)"
        )
        warm_up_kernels()  # the ILP's kernels too: no compile inside a 60 s limit
        if args.decomposition_limits:
            decomposition_study(
                [int(seed) for seed in args.city_seeds.split(",")],
                [int(k) for k in args.k.split(",")],
                args.decomposition_limits,
                args.region_rows,
                args.region_threads,
            )
            return
        city_table(
            [int(seed) for seed in args.city_seeds.split(",")],
            [int(k) for k in args.k.split(",")],
            args.time_limit,
            plain=not args.no_plain,
        )
        return
    import multiset_multicover  # noqa: F401 - fail early when the bench extra is missing

    print(
        f"# keyframe selection benchmark, {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC"
    )
    print(
        f"# machine: {machine()}; Python {platform.python_version()}, numpy {np.__version__}, "
        f"scipy {scipy.__version__}, highspy {highspy.HIGHS_VERSION_MAJOR}."
        f"{highspy.HIGHS_VERSION_MINOR}.{highspy.HIGHS_VERSION_PATCH}, numba {numba.__version__}"
    )
    print(
        f"# greedy kernels' first call (JIT compile or cache load): {jit_compile_seconds():.2f} s"
    )
    print(
        f"# street scenes: seed {args.seed}, edge when >= {args.min_shared} shared points; "
        f"ILP / plain HiGHS time limit {args.time_limit:g} s, exact {args.exact_time_limit:g} s"
    )
    print(
        f"# seconds are CPU seconds (greedy DS, greedy total and mm cover: per call, best of "
        f"{args.repeats} batches of N calls lasting >= 0.2 s; greedy DS and mm cover measured in "
        "interleaved rounds, bench/timing.py); sizes after pre-processing; "
        "gap = (size - bound) / size; '-' = not run"
    )
    sizes = [int(size) for size in args.sizes.split(",") if size]
    density = (
        ""
        if args.cameras_per_metre == CAMERAS_PER_METRE
        else f" ({args.cameras_per_metre:g} cams/m)"
    )
    graphs = [
        (
            f"street {n}{density}",
            street_graph(n, args.min_shared, args.seed, args.cameras_per_metre),
        )
        for n in sizes
    ]
    if not args.no_real:
        graphs += real_graphs([float(t) for t in args.real_thresholds.split(",")])
    if args.scan_vs_heap:
        scan_vs_heap(graphs, [int(k) for k in args.k.split(",")], args.repeats)
        return
    header = (
        "| graph | k | V | E | greedy DS | greedy CDS | Alg. 1 DS / CDS (no pruning) "
        "| greedy DS s | greedy total s | mm size | mm cover s | mm build s | speed-up DS "
        "| ILP DS | ILP bound | ILP gap | ILP s | ILP CDS | ILP/greedy DS "
        "| plain size | plain bound | plain gap | exact CDS | exact bound | exact s (wall) |"
    )
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    for name, graph in graphs:
        for k in map(int, args.k.split(",")):
            keep = np.flatnonzero(~uncoverable_vertices(graph.adjacency, k))
            pruned = sp.csr_matrix(graph.adjacency[keep][:, keep])
            v, e = pruned.shape[0], pruned.nnz // 2
            if v == 0:
                print(f"| {name} | {k} | 0 | 0 | (every vertex removed by pre-processing) |")
                continue
            # The same pre-processed CSR input select_keyframes hands the greedy.
            local = _LocalGraph.from_adjacency(induced_subgraph(graph.adjacency, keep))
            indptr, indices = local.indptr, local.indices
            calls = {"greedy": lambda: greedy_dominating_set(indptr, indices, k, prune=True)}  # noqa: B023
            with_mm = args.mm_max_vertices is None or v <= args.mm_max_vertices
            if with_mm:
                instance, build_s = multicover_instance(local.adjacency)
                # cover() starts from the full instance on every call (checked: same output).
                calls["mm"] = lambda: instance.cover(k)  # noqa: B023
            timed = interleaved_best_of(calls, repeats=args.repeats)
            greedy_ds_s = timed["greedy"].cpu
            whole = best_of(
                lambda: select_keyframes(graph, cover_number=k, method="greedy"),  # noqa: B023
                repeats=args.repeats,
            )
            greedy_s, greedy = whole.cpu, whole.result
            plain_ds = greedy_dominating_set(indptr, indices, k)
            plain_cds = int(plain_ds.sum()) + greedy_connect(indptr, indices, plain_ds).size
            if with_mm:
                mm_size = len(timed["mm"].result)
                mm = mm_cells(mm_size, timed["mm"].cpu, build_s, greedy_ds_s)
            else:
                mm = mm_cells(None, None, None, greedy_ds_s)
            started = time.process_time()
            ilp = select_keyframes(graph, cover_number=k, method="ilp", time_limit=args.time_limit)
            ilp_s = time.process_time() - started
            ilp_ds, ilp_bound = len(ilp.dominating_set), ilp.dominating_set_lower_bound
            if v <= args.plain_max_vertices:
                plain_size, plain_bound, _ = plain_highs(pruned, k, args.time_limit)
                plain = f"{plain_size:.0f} | {plain_bound:.0f} | {gap(plain_size, plain_bound):.1%}"
            else:
                plain = "- | - | -"
            if v <= args.exact_max_vertices:
                started = time.process_time()
                exact = select_keyframes(
                    graph, cover_number=k, method="exact", time_limit=args.exact_time_limit
                )
                exact_s = time.process_time() - started
                mark = "" if exact.optimal else " (not proved)"
                exact_cells = (
                    f"{exact.size}{mark} | {exact.lower_bound} "
                    f"| {exact_s:.1f} ({exact.runtime_s:.1f})"
                )
            else:
                exact_cells = "- | - | -"
            greedy_ds = len(greedy.dominating_set)
            print(
                f"| {name} | {k} | {v} | {e} | {greedy_ds} | {greedy.size} "
                f"| {int(plain_ds.sum())} / {plain_cds} "
                f"| {seconds(greedy_ds_s)} | {seconds(greedy_s)} | {mm} "
                f"| {ilp_ds} | {ilp_bound} | {gap(ilp_ds, ilp_bound):.1%} | {ilp_s:.1f} "
                f"| {ilp.size} "
                f"| {ilp_ds / greedy_ds:.3f} | {plain} | {exact_cells} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
