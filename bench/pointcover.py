"""Benchmark: point-cloud reduction (Park et al. / Li et al.) on real and synthetic SfM models.

For every instance and b, in fresh child processes (so peak memory is per run):
  * our greedy K-cover (lazy, batched; redundant points removed) -- ``min_point_cover(greedy)``
  * ``multiset_multicover.GreedyCoverInstance.cover`` (C++ greedy on PyPI) on the same instance,
    instance building excluded, capped at ``--mmc-cap`` seconds ("> cap" when it does not finish)
  * our ILP (Eq. (2)) under ``--time-limit``: its LP bound (column generation, interior point),
    its size, proven bound and seconds.
Instances: the lund_door ground truth, pycolmap models of the shared sets (tests/sfm_cache.py,
built once and cached), synthetic street scenes of 100k points and of Dubrovnik6K scale.

    .venv/bin/python bench/pointcover.py                 # everything (about 30 minutes)
    .venv/bin/python bench/pointcover.py --quick         # real models and the 100k scene only
"""

from __future__ import annotations

import argparse
import json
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


def run_ours(spec: dict, b: int, time_limit: float, queue: mp.Queue) -> None:
    from app.core.pointcover import min_point_cover

    visibility = load_visibility(spec)
    result: dict = {
        "images": visibility.shape[0],
        "points": visibility.shape[1],
        "observations": int(visibility.nnz),
    }
    started, cpu = time.perf_counter(), time.process_time()
    greedy = min_point_cover(visibility, min_points=b)
    result["greedy_size"] = greedy.size
    result["greedy_s"] = time.perf_counter() - started
    result["greedy_cpu_s"] = time.process_time() - cpu
    ilp = min_point_cover(visibility, min_points=b, method="ilp", time_limit=time_limit)
    result.update(
        ilp_size=ilp.size,
        ilp_bound=ilp.lower_bound,
        ilp_optimal=ilp.optimal,
        ilp_s=ilp.runtime_s,
        ilp_status=ilp.status,
        lp_bound=ilp.lp_bound,
        lp_s=ilp.stats.get("lp_seconds"),
        peak_mib=_peak_mib(),
    )
    queue.put(result)


def run_mmc(spec: dict, b: int, queue: mp.Queue) -> None:
    import multiset_multicover as mmc
    import numpy as np

    visibility = load_visibility(spec)
    csc = visibility.tocsc()
    instance = mmc.GreedyCoverInstance(visibility.shape[0])
    for column in range(csc.shape[1]):
        rows = csc.indices[csc.indptr[column] : csc.indptr[column + 1]]
        if rows.size:
            instance.add_multiset(rows.tolist())
    required = np.minimum(np.diff(visibility.indptr), b)
    queue.put({"built": True})
    started = time.perf_counter()
    solution = instance.cover([int(r) for r in required])
    queue.put({"mmc_size": len(solution), "mmc_s": time.perf_counter() - started,
               "mmc_peak_mib": _peak_mib()})  # fmt: skip


def in_child(target, args: tuple, timeout: float, *, setup_timeout: float = 0.0) -> dict | None:  # noqa: ANN001
    """Run ``target(*args, queue)`` in a fresh process; its last message, or None on timeout.

    A child may first send ``{"built": True}``: the ``timeout`` then counts from that message
    (instance building excluded), ``setup_timeout`` bounds the time before it.
    """
    context = mp.get_context("spawn")
    queue = context.Queue()
    process = context.Process(target=target, args=(*args, queue))
    process.start()
    deadline = time.monotonic() + timeout + setup_timeout
    result = None
    built = False
    while time.monotonic() < deadline:
        try:
            message = queue.get(timeout=1.0)
        except Exception:  # noqa: BLE001 - queue.Empty: keep waiting while the child lives
            if not process.is_alive():
                break
            continue
        if message.get("built"):
            built = True
            deadline = time.monotonic() + timeout
            continue
        result = message
        break
    if process.is_alive():
        process.kill()
    process.join()
    if result is None and setup_timeout and not built:
        return {"build_timeout": True}
    return result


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
    import highspy
    import multiset_multicover  # noqa: F401
    import numpy
    import scipy

    try:
        from importlib.metadata import version

        mmc_version = version("multiset_multicover")
        highs_version = version("highspy")
    except Exception:  # noqa: BLE001
        mmc_version = highs_version = "?"
    del highspy
    return (
        f"python {platform.python_version()}, numpy {numpy.__version__}, "
        f"scipy {scipy.__version__}, highspy {highs_version}, "
        f"multiset_multicover {mmc_version}"
    )


def fmt(value, digits: int = 1) -> str:  # noqa: ANN001
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:,.{digits}f}"
    return f"{value:,}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the Dubrovnik-scale scene")
    parser.add_argument("--b", type=int, nargs="+", default=[20, 80])
    parser.add_argument(
        "--time-limit", type=float, default=300.0, help="ILP limit at Dubrovnik scale (s)"
    )
    parser.add_argument(
        "--small-time-limit", type=float, default=120.0, help="ILP limit on the others (s)"
    )
    parser.add_argument("--mmc-cap", type=float, default=300.0, help="multiset_multicover cap (s)")
    parser.add_argument(
        "--mmc-build-cap", type=float, default=900.0,
        help="give up on multiset_multicover when building its instance takes longer (s)",
    )  # fmt: skip
    parser.add_argument("--json", type=Path, default=None, help="also write raw rows here")
    args = parser.parse_args(argv)

    instances = _real_instances() + (SYNTHETIC[:1] if args.quick else SYNTHETIC)
    print(f"# Point-cloud reduction benchmark, {datetime.now(UTC):%Y-%m-%d %H:%M} UTC")
    print(f"# machine: {machine()}")
    print(f"# {versions()}")
    print(
        f"# ILP time limit {args.time_limit:.0f} s at Dubrovnik scale, "
        f"{args.small_time_limit:.0f} s elsewhere; multiset_multicover cap "
        f"{args.mmc_cap:.0f} s; seconds are wall clock (greedy CPU seconds in brackets)\n"
    )
    header = ("| instance | images | points | observations | b | greedy size | greedy s | "
              "mmc size | mmc s | greedy speed-up | LP bound | LP s | ILP size | ILP bound | "
              "ILP gap to LP | ILP s | peak MiB |")  # fmt: skip
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    rows = []
    for name, spec in instances:
        limit = args.time_limit if spec.get("points", 0) >= 1_000_000 else args.small_time_limit
        for b in args.b:
            ours = in_child(run_ours, (spec, b, limit), limit * 3 + 600)
            if ours is None:
                print(f"| {name} | failed | | | {b} |" + " |" * 12, flush=True)
                continue
            mmc = in_child(run_mmc, (spec, b), args.mmc_cap, setup_timeout=args.mmc_build_cap)
            mmc = mmc or {}
            mmc_ok = "mmc_s" in mmc and mmc["mmc_s"] <= args.mmc_cap
            mmc_time = (
                fmt(mmc["mmc_s"], 2) if mmc_ok
                else f"not timed (build > {args.mmc_build_cap:.0f} s)" if mmc.get("build_timeout")
                else f"> {args.mmc_cap:.0f}"
            )  # fmt: skip
            lp, size = ours["lp_bound"], ours["ilp_size"]
            gap = (size - lp) / lp * 100 if lp else None
            speedup = mmc["mmc_s"] / ours["greedy_s"] if mmc_ok else None
            row = {"instance": name, "b": b, **ours, **mmc}
            rows.append(row)
            print(
                f"| {name} | {fmt(ours['images'])} | {fmt(ours['points'])} | "
                f"{fmt(ours['observations'])} | {b} | {fmt(ours['greedy_size'])} | "
                f"{fmt(ours['greedy_s'], 2)} ({fmt(ours['greedy_cpu_s'], 2)}) | "
                f"{fmt(mmc.get('mmc_size')) if mmc_ok else '-'} | "
                f"{mmc_time} | "
                f"{fmt(speedup) + 'x' if speedup else '-'} | {fmt(lp)} | {fmt(ours['lp_s'])} | "
                f"{fmt(size)} | {fmt(ours['ilp_bound'])}"
                f"{' (optimal)' if ours['ilp_optimal'] else ''}"
                f" | {fmt(gap, 2) + '%' if gap is not None else '-'} | {fmt(ours['ilp_s'])} | "
                f"{fmt(ours['peak_mib'], 0)} |",
                flush=True,
            )
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
