"""CPU time per read request, of the server and of the load generator: a measure of the read
path's cost that a shared, busy machine distorts far less than requests per second.

Starts ``slimloc serve`` and drives the read endpoints exactly as ``bench/load.py`` does (its
server, seed, writer and clients), then prints, per client count, the requests, req/s, p50/p99,
the CPU seconds of the ``slimloc serve`` process (all its threads, not its worker processes) and
of this process (the clients) per request, and the 1-minute load average before and after.
Every request goes to 127.0.0.1; a run lasts ``--duration`` seconds after a 3 s warm-up.

    python bench/cpu_per_request.py --clients 1 50
    python bench/cpu_per_request.py --server-root /path/to/other/checkout --backend postgresql
    python bench/cpu_per_request.py --unique   # every request misses the read cache

``--unique`` gives every request a query string of its own (``?n=<count>``, which the
endpoints ignore), so the read cache (app/api/read_cache.py) answers none of them from memory:
what the cache costs a request it cannot help; ``READ_CACHE_BYTES=0`` in the environment turns
it off in the server, the baseline.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from bench.load import (  # noqa: E402 -- after the path set-up above
    Call,
    HeldWriter,
    key_headers,
    read_calls,
    run_load,
    seeded_server,
)


def process_cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` (all its threads), from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--backend", choices=("sqlite", "postgresql"), default="sqlite")
    parser.add_argument("--clients", type=int, nargs="+", default=[1, 50])
    parser.add_argument("--duration", type=float, default=15.0, help="seconds per client count")
    parser.add_argument(
        "--unique", action="store_true", help="a query string of its own for every request"
    )
    parser.add_argument(
        "--server-root", type=Path, default=REPO_ROOT, help="checkout whose code serves"
    )
    args = parser.parse_args(argv)
    if any(count < 1 or count > 1000 for count in args.clients):
        parser.error("--clients: each count must be in 1..1000")
    if not 0 < args.duration <= 600:
        parser.error("--duration: 0 < seconds <= 600")
    print(f"# server code: {args.server_root}, {os.cpu_count()} CPUs")
    print(
        "| backend | clients | requests | req/s | errors | p50 ms | p99 ms | server CPU ms/req "
        "| client CPU ms/req | load avg |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    with (
        tempfile.TemporaryDirectory(prefix="slimloc-cpu-") as folder,
        contextlib.ExitStack() as stack,
    ):
        database_url, rows, base_url, process = seeded_server(
            stack, Path(folder), args.backend, workers=2, server_root=args.server_root
        )
        calls = read_calls(rows.reduction_id)
        if args.unique:
            # More distinct calls than a run sends (~300 req/s at most here), each of the read
            # calls with a count of its own; the clients start far apart in the list, so none
            # sends a call another has sent.
            calls = [
                Call(call.method, f"{call.path}?n={number}", call.options)
                for number in range(20_000)
                for call in calls
            ]
        for clients in args.clients:
            writer = HeldWriter(database_url, rows.running_id, hold_s=0.05, every_s=0.2)
            writer.start()
            try:
                stride = len(calls) // clients if args.unique else 1
                run_load(
                    base_url,
                    calls,
                    clients=clients,
                    duration_s=3,
                    headers=key_headers(rows),
                    start_stride=stride,
                )
                load_before = os.getloadavg()[0]
                server_before, client_before = process_cpu_s(process.pid), time.process_time()
                result = run_load(
                    base_url,
                    calls,
                    clients=clients,
                    duration_s=args.duration,
                    headers=key_headers(rows),
                    start_stride=stride,
                )
                server_s = process_cpu_s(process.pid) - server_before
                client_s = time.process_time() - client_before
            finally:
                writer.stop()
            requests = max(result.requests, 1)
            errors = ", ".join(f"{k}: {v}" for k, v in sorted(result.errors.items())) or "0"
            print(
                f"| {args.backend} | {clients} | {result.requests} | "
                f"{result.requests / result.duration_s:.1f} | {errors} | "
                f"{result.percentile(0.5) * 1000:.0f} | {result.percentile(0.99) * 1000:.0f} | "
                f"{server_s * 1000 / requests:.2f} | {client_s * 1000 / requests:.2f} | "
                f"{load_before:.1f} -> {os.getloadavg()[0]:.1f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
