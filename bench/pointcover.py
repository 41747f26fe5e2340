"""Benchmark: point-cloud reduction (Park et al. / Li et al.) on real and synthetic SfM models.

For every instance and b, in fresh child processes (so peak memory is per run):
  * our greedy K-cover (numba lazy greedy + redundant-point removal) and ``multiset_multicover``'s
    greedy (C++ on PyPI) on the same instance, each split as the issue times it: the instance
    (ours: ``point_cover_problem``, i.e. pattern check, r_f, costs and the per-point image lists;
    theirs: ``GreedyCoverInstance`` + ``add_multiset`` per point) and the cover (ours:
    ``PointCoverProblem.greedy()``; theirs: ``cover(r)``), plus our full
    ``min_point_cover(visibility)`` call (instance, cover, bound and report); all in one
    process, best of ``--repeats`` (each measurement loops the call for at least 0.2 s; the
    two covers in interleaved rounds, ``bench/timing.py``, so that a noisy spell of the machine
    falls on both sides), wall and CPU seconds; numba's JIT compilation is reported once, in
    the header;
  * our ILP (Eq. (2)) under ``--time-limit``: its LP bound (column generation, interior point),
    its size, proven bound and seconds.
Instances: the lund_door ground truth, pycolmap models of the shared sets (tests/sfm_cache.py,
built once and cached), synthetic street scenes of 100k points and of Dubrovnik6K scale.
mmc's cover does not finish at Dubrovnik scale in any sensible time; it has its own invocation,
capped in CPU seconds (RLIMIT_CPU in the child, so the machine's load does not distort it).

    .venv/bin/python bench/pointcover.py                     # everything (about 30 minutes)
    .venv/bin/python bench/pointcover.py --quick             # real models and the 100k scene
    .venv/bin/python bench/pointcover.py --quick --no-ilp    # greedy vs mmc only (minutes)
    .venv/bin/python bench/pointcover.py --only-dubrovnik-mmc  # mmc at 1.5M points, <= 2x900 CPU s
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import platform
import resource
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from bench.timing import best_of, cpu_seconds, interleaved_best_of  # noqa: E402

SHARED = REPO.parent / "shared" / "datasets"
CACHE = REPO / ".cache" / "bench"


def _real_instances() -> list[tuple[str, dict]]:
    out = [
        (
            "lund_door GT",
            {"kind": "model", "path": str(SHARED / "lund_door" / "colmap_ground_truth")},
        )
    ]
    cache = REPO / ".cache" / "tests"
    if SHARED.is_dir():
        for name in ("lund_door", "strecha_castle_P30", "strecha_fountain_P11", "sceaux_castle",
                     "sacre_coeur"):  # fmt: skip
            out.append(
                (f"{name} (pycolmap)", {"kind": "pycolmap", "set": name, "cache": str(cache)})
            )
    return out


SYNTHETIC = [
    ("street 1k img / 100k pts", {"kind": "street", "images": 1000, "points": 100_000, "seed": 0}),
    ("street 6k img / 1.5M pts (Dubrovnik scale)",
     {"kind": "street", "images": 6000, "points": 1_500_000, "seed": 0}),
]  # fmt: skip


def load_visibility(spec: dict):  # noqa: ANN201 - scipy CSR
    import scipy.sparse as sp

    from app.core.pointcover import visibility_matrix
    from app.core.sfm_io import read_model

    if spec["kind"] == "model":
        return visibility_matrix(read_model(Path(spec["path"])))[0]
    if spec["kind"] == "pycolmap":
        from tests.sfm_cache import colmap_model

        folder = colmap_model(SHARED, Path(spec["cache"]), spec["set"])
        return visibility_matrix(read_model(folder))[0]
    CACHE.mkdir(parents=True, exist_ok=True)
    path = CACHE / f"street-{spec['images']}-{spec['points']}-{spec['seed']}.npz"
    if not path.is_file():
        from bench.street_scene import street_scene

        scene = street_scene(spec["images"], spec["points"], seed=spec["seed"])
        tmp = path.with_suffix(".tmp.npz")
        sp.save_npz(tmp, scene.visibility)
        os.replace(tmp, path)
    return sp.load_npz(path).tocsr()


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def mmc_instance(visibility):  # noqa: ANN001, ANN201 - scipy CSR -> GreedyCoverInstance
    """``multiset_multicover``'s instance of the same covering problem: one multiset per point.

    The per-point image lists are cut from the CSC arrays in one ``np.split`` and converted in
    bulk, so only ``add_multiset`` itself runs per point (7 s at Dubrovnik scale here).
    """
    import multiset_multicover as mmc
    import numpy as np

    csc = visibility.tocsc()
    csc.sort_indices()
    instance = mmc.GreedyCoverInstance(visibility.shape[0])
    for rows in np.split(csc.indices, csc.indptr[1:-1]):
        if rows.size:
            instance.add_multiset(rows.tolist())
    return instance


def mmc_required(visibility, b: int) -> list[int]:  # noqa: ANN001 - scipy CSR
    import numpy as np

    return [int(r) for r in np.minimum(np.diff(visibility.indptr), b)]


def run_greedy_vs_mmc(
    spec: dict, b: int, with_mmc: bool, repeats: int, queue: mp.SimpleQueue
) -> None:
    """Our greedy and ``multiset_multicover``'s timed in one process, one after the other.

    Ours: ``point_cover_problem(visibility, min_points=b)`` (the instance), ``problem.greedy()``
    on it (the cover: lazy greedy and redundant-point removal), and ``min_point_cover(visibility,
    min_points=b)`` in full (instance, cover, aggregate bound, result); JIT compilation
    excluded by a warm-up call. mmc: its instance (``add_multiset`` per point) and
    ``cover(required)`` (the list of ``r_f`` built before).
    """
    import numpy as np

    from app.core.pointcover import min_point_cover, point_cover_problem

    visibility = load_visibility(spec)
    result: dict = {
        "images": visibility.shape[0],
        "points": visibility.shape[1],
        "observations": int(visibility.nnz),
    }
    min_point_cover(visibility[: min(visibility.shape[0], 20)], min_points=b)  # JIT warm-up
    instance = best_of(lambda: point_cover_problem(visibility, min_points=b), repeats=repeats)
    problem = instance.result
    ours = best_of(lambda: min_point_cover(visibility, min_points=b), repeats=repeats)
    covers = {"ours": problem.greedy}
    if with_mmc:
        built = best_of(lambda: mmc_instance(visibility), repeats=repeats, budget=30.0)
        mmc_cover, required = built.result, mmc_required(visibility, b)
        covers["mmc"] = lambda: mmc_cover.cover(required)
    # The two covers in interleaved rounds: a noisy spell of the machine falls on both sides.
    timed = interleaved_best_of(covers, repeats=repeats, budget=60.0)
    cover = timed["ours"]
    assert int(np.count_nonzero(cover.result)) == ours.result.size  # the same greedy
    result.update(
        greedy_size=ours.result.size,
        instance_s=instance.wall,
        instance_cpu_s=instance.cpu,
        cover_s=cover.wall,
        cover_cpu_s=cover.cpu,
        greedy_s=ours.wall,
        greedy_cpu_s=ours.cpu,
        greedy_loops=ours.loops,
        greedy_measurements=ours.measurements,
    )
    if with_mmc:
        mmc = timed["mmc"]
        result.update(
            mmc_size=len(mmc.result),
            mmc_instance_s=built.wall,
            mmc_instance_cpu_s=built.cpu,
            mmc_s=mmc.wall,
            mmc_cpu_s=mmc.cpu,
            mmc_loops=mmc.loops,
            mmc_measurements=mmc.measurements,
        )
    result["peak_mib"] = _peak_mib()
    queue.put(result)


def run_ilp(spec: dict, b: int, time_limit: float, queue: mp.SimpleQueue) -> None:
    from app.core.pointcover import min_point_cover

    visibility = load_visibility(spec)
    ilp = min_point_cover(visibility, min_points=b, method="ilp", time_limit=time_limit)
    queue.put(
        {
            "ilp_size": ilp.size,
            "ilp_bound": ilp.lower_bound,
            "ilp_optimal": ilp.optimal,
            "ilp_s": ilp.runtime_s,
            "ilp_status": ilp.status,
            "lp_bound": ilp.lp_bound,
            "lp_s": ilp.stats.get("lp_seconds"),
            "ilp_peak_mib": _peak_mib(),
        }
    )


def run_jit_compile(cache_dir: str | None, queue: mp.SimpleQueue) -> None:
    """Seconds of the first two ``min_point_cover`` calls in a fresh process (the greedy, whose
    kernels -- transpose, coverage, heap, lazy greedy, prune, bound -- are all the ILP uses).

    ``cache_dir``: an empty NUMBA_CACHE_DIR (compilation, once per install) or None (the
    install's cache: loading the compiled kernels).
    """
    if cache_dir is not None:
        os.environ["NUMBA_CACHE_DIR"] = cache_dir
    started = time.perf_counter()
    import numpy as np
    import scipy.sparse as sp

    from app.core.pointcover import min_point_cover

    imported = time.perf_counter() - started
    visibility = sp.csr_matrix(np.eye(4, 6, dtype=np.uint8) + np.eye(4, 6, 1, dtype=np.uint8))
    started = time.perf_counter()
    min_point_cover(visibility, min_points=2)
    first = time.perf_counter() - started
    started = time.perf_counter()
    min_point_cover(visibility, min_points=2)
    second = time.perf_counter() - started
    queue.put({"import_s": imported, "first_s": first, "second_s": second})


def run_mmc_capped(spec: dict, b: int, cap_cpu_s: float, queue: mp.SimpleQueue) -> None:
    """``cover(required)`` at most ``cap_cpu_s`` CPU seconds (RLIMIT_CPU: SIGXCPU ends it)."""
    visibility = load_visibility(spec)
    started, cpu = time.perf_counter(), cpu_seconds()
    instance = mmc_instance(visibility)
    required = mmc_required(visibility, b)
    queue.put(
        {
            "built": True,
            "build_s": time.perf_counter() - started,
            "build_cpu_s": cpu_seconds() - cpu,
        }
    )
    limit = math.ceil(cpu_seconds() + cap_cpu_s)
    resource.setrlimit(resource.RLIMIT_CPU, (limit, limit + 10))
    started, cpu = time.perf_counter(), cpu_seconds()
    solution = instance.cover(required)
    queue.put(
        {
            "mmc_size": len(solution),
            "mmc_s": time.perf_counter() - started,
            "mmc_cpu_s": cpu_seconds() - cpu,
            "mmc_peak_mib": _peak_mib(),
        }
    )


def in_child(target, args: tuple, timeout: float) -> dict:  # noqa: ANN001
    """Run ``target(*args, queue)`` in a fresh process; all its messages merged.

    ``exitcode`` is the child's (negative: the signal that ended it); ``timed_out`` when it was
    killed after ``timeout`` wall seconds. A SimpleQueue writes each message at once: a child
    killed inside a long C call (which holds the GIL) loses nothing it sent before.
    """
    context = mp.get_context("spawn")
    queue = context.SimpleQueue()
    process = context.Process(target=target, args=(*args, queue))
    process.start()
    deadline = time.monotonic() + timeout
    merged: dict = {}
    while time.monotonic() < deadline and process.is_alive():
        process.join(timeout=0.5)
        while not queue.empty():
            merged.update(queue.get())
    timed_out = process.is_alive()
    if timed_out:
        process.kill()
    process.join()
    while not queue.empty():
        merged.update(queue.get())
    merged.update(exitcode=process.exitcode, timed_out=timed_out)
    return merged


def machine() -> str:
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()
    return f"{os.cpu_count()} cores, {model}; load average {load[0]:.1f} at start"


def versions() -> str:
    from importlib.metadata import version

    import numpy
    import scipy

    return (
        f"python {platform.python_version()}, numpy {numpy.__version__}, "
        f"scipy {scipy.__version__}, numba {version('numba')}, highspy {version('highspy')}, "
        f"multiset_multicover {version('multiset_multicover')}"
    )


def fmt(value, digits: int = 1) -> str:  # noqa: ANN001
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:,.{digits}f}"
    return f"{value:,}"


def fmt_s(value: float | None) -> str:
    """Seconds with three significant digits (the tiny models run in microseconds)."""
    if value is None:
        return "-"
    if value < 1:
        return f"{value * 1000:.3g} ms"
    return f"{value:,.3g} s" if value < 100 else f"{value:,.0f} s"


def jit_report() -> str:
    import tempfile

    with tempfile.TemporaryDirectory(prefix="slimloc-numba-") as empty:
        compiled = in_child(run_jit_compile, (empty,), 600)
    cached = in_child(run_jit_compile, (None,), 600)
    return (
        f"numba JIT: first call {compiled.get('first_s', math.nan):.2f} s with an empty cache "
        f"(compilation, once per install), {cached.get('first_s', math.nan):.2f} s with the "
        f"install's cache (loading), then {cached.get('second_s', math.nan) * 1e3:.2f} ms; "
        f"importing app.core.pointcover {cached.get('import_s', math.nan):.2f} s"
    )


def dubrovnik_mmc(args: argparse.Namespace) -> int:
    """``--only-dubrovnik-mmc``: mmc's ``cover`` at Dubrovnik scale, CPU-capped, vs our greedy."""
    name, spec = SYNTHETIC[1]
    print(f"# multiset_multicover at Dubrovnik scale, {datetime.now(UTC):%Y-%m-%d %H:%M} UTC")
    print(f"# machine: {machine()}")
    print(f"# {versions()}")
    print(f"# instance: {name}; mmc cover capped at {args.mmc_cpu_cap:.0f} CPU s (RLIMIT_CPU)\n")
    header = ("| instance | b | greedy size | greedy CPU s (wall) | mmc build s | mmc size | "
              "mmc cover CPU s (wall) | mmc / greedy CPU |")  # fmt: skip
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    rows = []
    for b in args.b:
        ours = in_child(run_greedy_vs_mmc, (spec, b, False, 3), 3600)
        mmc = in_child(run_mmc_capped, (spec, b, args.mmc_cpu_cap), args.mmc_cpu_cap * 3 + 600)
        finished = "mmc_cpu_s" in mmc
        mmc_cpu = (
            f"{mmc['mmc_cpu_s']:,.0f} ({mmc['mmc_s']:,.0f})" if finished
            else f"> {args.mmc_cpu_cap:.0f} (not finished; exit {mmc.get('exitcode')})"
        )  # fmt: skip
        ratio = (mmc["mmc_cpu_s"] if finished else args.mmc_cpu_cap) / ours["greedy_cpu_s"]
        rows.append({"instance": name, "b": b, **ours, **mmc})
        print(
            f"| {name} | {b} | {fmt(ours['greedy_size'])} | {ours['greedy_cpu_s']:.2f} "
            f"({ours['greedy_s']:.2f}) | {mmc.get('build_s', math.nan):.1f} | "
            f"{fmt(mmc.get('mmc_size')) if finished else '-'} | {mmc_cpu} | "
            f"{'' if finished else '> '}{ratio:,.0f}x |",
            flush=True,
        )
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the Dubrovnik-scale scene")
    parser.add_argument(
        "--only-dubrovnik-mmc", action="store_true",
        help="only multiset_multicover's cover at Dubrovnik scale (CPU-capped) vs our greedy",
    )  # fmt: skip
    parser.add_argument("--no-ilp", action="store_true", help="greedy and mmc columns only")
    parser.add_argument(
        "--only", nargs="+", default=None,
        help="only the instances whose name contains one of these (e.g. Dubrovnik)",
    )  # fmt: skip
    parser.add_argument("--b", type=int, nargs="+", default=[20, 80])
    parser.add_argument("--repeats", type=int, default=5, help="best of N timings")
    parser.add_argument(
        "--time-limit", type=float, default=300.0, help="ILP limit at Dubrovnik scale (s)"
    )
    parser.add_argument(
        "--small-time-limit", type=float, default=120.0, help="ILP limit on the others (s)"
    )
    parser.add_argument(
        "--mmc-cpu-cap", type=float, default=900.0,
        help="--only-dubrovnik-mmc: CPU seconds mmc's cover may take",
    )  # fmt: skip
    parser.add_argument("--json", type=Path, default=None, help="also write raw rows here")
    args = parser.parse_args(argv)
    if args.only_dubrovnik_mmc:
        return dubrovnik_mmc(args)

    instances = _real_instances() + (SYNTHETIC[:1] if args.quick else SYNTHETIC)
    if args.only is not None:
        instances = [(n, spec) for n, spec in instances if any(key in n for key in args.only)]
    print(f"# Point-cloud reduction benchmark, {datetime.now(UTC):%Y-%m-%d %H:%M} UTC")
    print(f"# machine: {machine()}")
    print(f"# {versions()}")
    print(f"# {jit_report()}")
    print(
        f"# greedy and mmc: best of {args.repeats} in one process, the covers in interleaved "
        "rounds (each measurement loops the call for >= 0.2 s), wall seconds (CPU in "
        "brackets); instance = point_cover_problem "
        "(ours: pattern, r_f, costs, per-point lists) / GreedyCoverInstance + add_multiset "
        "(mmc); cover = PointCoverProblem.greedy() (lazy greedy + redundant-point removal) / "
        "cover(r) (mmc); full call = min_point_cover(visibility) (instance, cover, bound, "
        "report); speed-up = mmc cover / our cover; mmc is not run at Dubrovnik scale "
        "here (--only-dubrovnik-mmc); "
        f"ILP time limit {args.time_limit:.0f} s at Dubrovnik scale, "
        f"{args.small_time_limit:.0f} s elsewhere\n"
    )
    header = ("| instance | images | points | observations | b | greedy size | instance s | "
              "cover s | full call s | mmc size | mmc instance s | mmc cover s | "
              "cover speed-up (CPU) | LP bound | LP s | ILP size | ILP bound | ILP gap to LP | "
              "ILP s | peak MiB |")  # fmt: skip
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    rows = []
    for name, spec in instances:
        dubrovnik = spec.get("points", 0) >= 1_000_000
        limit = args.time_limit if dubrovnik else args.small_time_limit
        for b in args.b:
            timing = in_child(run_greedy_vs_mmc, (spec, b, not dubrovnik, args.repeats), 3600)
            if "greedy_s" not in timing:
                print(f"| {name} | failed (exit {timing.get('exitcode')}) | | | {b} |" + " |" * 15)
                continue
            ilp = {} if args.no_ilp else in_child(run_ilp, (spec, b, limit), limit * 3 + 600)
            speedup = timing["mmc_s"] / timing["cover_s"] if "mmc_s" in timing else None
            speedup_cpu = (
                timing["mmc_cpu_s"] / max(timing["cover_cpu_s"], 1e-9)
                if "mmc_s" in timing
                else None
            )
            lp, size = ilp.get("lp_bound"), ilp.get("ilp_size")
            gap = (size - lp) / lp * 100 if lp and size is not None else None
            peak = max(timing["peak_mib"], ilp.get("ilp_peak_mib", 0.0))
            rows.append({"instance": name, "b": b, **timing, **ilp})
            print(
                f"| {name} | {fmt(timing['images'])} | {fmt(timing['points'])} | "
                f"{fmt(timing['observations'])} | {b} | {fmt(timing['greedy_size'])} | "
                f"{fmt_s(timing['instance_s'])} ({fmt_s(timing['instance_cpu_s'])}) | "
                f"{fmt_s(timing['cover_s'])} ({fmt_s(timing['cover_cpu_s'])}) | "
                f"{fmt_s(timing['greedy_s'])} ({fmt_s(timing['greedy_cpu_s'])}) | "
                f"{fmt(timing.get('mmc_size'))} | "
                f"{fmt_s(timing.get('mmc_instance_s'))} "
                f"({fmt_s(timing.get('mmc_instance_cpu_s'))}) | "
                f"{fmt_s(timing.get('mmc_s'))} ({fmt_s(timing.get('mmc_cpu_s'))}) | "
                f"{fmt(speedup) + 'x' if speedup else '-'} "
                f"({fmt(speedup_cpu) + 'x' if speedup_cpu else '-'}) | "
                f"{fmt(lp)} | {fmt(ilp.get('lp_s'))} | "
                f"{fmt(size)} | {fmt(ilp.get('ilp_bound'))}"
                f"{' (optimal)' if ilp.get('ilp_optimal') else ''}"
                f" | {fmt(gap, 2) + '%' if gap is not None else '-'} | {fmt(ilp.get('ilp_s'))} | "
                f"{fmt(peak, 0)} |",
                flush=True,
            )
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
