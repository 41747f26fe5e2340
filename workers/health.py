"""Liveness of ``slimloc worker``: each consumer process beats a file, a check reads them.

The container healthcheck of a worker must say whether *its* consumer processes are consuming,
not whether a fresh process can reach Redis. So each master (workers.supervisor.run_consumers)
keeps a folder ``<tmp>/slimloc-worker-health/<master pid>/`` (``<tmp>`` is
:func:`tempfile.gettempdir`, i.e. ``TMPDIR`` or ``/tmp``) holding

- ``pool``: the pids of its consumer processes, one a line, rewritten when one is replaced;
- ``<pid>``: touched every :data:`BEAT_INTERVAL_S` by that consumer while its dramatiq consumer
  and worker threads are all alive.

``python -m workers.health`` exits 0 when at least one master is alive and each of its consumers
beat within ``--max-age`` seconds (a consumer started since is given ``--max-age`` from the
``pool`` rewrite to beat first), else prints one line saying which and exits 1. A frozen or
wedged process, a consumer whose dramatiq threads died, or a master that is gone all fail it.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Iterable, Sequence
from pathlib import Path

from app.store import process_exists

BEAT_INTERVAL_S = 1.0
DEFAULT_MAX_AGE_S = 15.0


def health_root() -> Path:
    return Path(tempfile.gettempdir()) / "slimloc-worker-health"


def pool_dir(master_pid: int) -> Path:
    return health_root() / str(master_pid)


def write_pool(master_pid: int, pids: Iterable[int]) -> None:
    """Record the master's consumer pids (atomically: a check never reads half a file)."""
    folder = pool_dir(master_pid)
    folder.mkdir(parents=True, exist_ok=True)
    staged = folder / "pool.tmp"
    staged.write_text("".join(f"{pid}\n" for pid in pids))
    staged.replace(folder / "pool")


def remove_pool(master_pid: int) -> None:
    shutil.rmtree(pool_dir(master_pid), ignore_errors=True)


class Heartbeat:
    """A consumer's beat: touches ``<pool dir>/<pid>`` at most once per :data:`BEAT_INTERVAL_S`."""

    def __init__(self, master_pid: int) -> None:
        self.path = pool_dir(master_pid) / str(os.getpid())
        self._last = 0.0

    def beat(self) -> None:
        now = time.monotonic()
        if now - self._last < BEAT_INTERVAL_S:
            return
        try:
            self.path.touch()
        except OSError:
            return  # the master removed its folder (stopping) or /tmp is full: the check tells
        self._last = now


def check(max_age_s: float = DEFAULT_MAX_AGE_S) -> str | None:
    """None when every live master's consumers beat within ``max_age_s``, else what is wrong."""
    root = health_root()
    folders = root.glob("*") if root.is_dir() else []
    masters = sorted(int(folder.name) for folder in folders if folder.name.isdigit())
    live = [pid for pid in masters if process_exists(pid)]
    if not live:
        return f"no running `slimloc worker` master has a heartbeat folder under {root}"
    now = time.time()
    for master in live:
        folder = pool_dir(master)
        try:
            pool = folder / "pool"
            pids = [int(line) for line in pool.read_text().split()]
            since = pool.stat().st_mtime
        except (OSError, ValueError):
            return f"worker master {master} has not recorded its processes yet"
        for pid in pids:
            try:
                last = (folder / str(pid)).stat().st_mtime
            except FileNotFoundError:
                last = since  # started since the pool was written: it has max_age_s to beat
            age = now - last
            if age > max_age_s:
                return (
                    f"worker process {pid} (master {master}) last beat {age:.0f} s ago "
                    f"(allowed {max_age_s:g} s)"
                )
    return None


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m workers.health",
        description="Exit 0 if the `slimloc worker` processes on this host are consuming.",
    )
    parser.add_argument(
        "--max-age",
        type=float,
        default=DEFAULT_MAX_AGE_S,
        help=f"seconds a consumer process may go without a beat (default {DEFAULT_MAX_AGE_S:g})",
    )
    args = parser.parse_args(argv)
    problem = check(args.max_age)
    if problem is not None:
        print(f"unhealthy: {problem}", file=sys.stderr)
        return 1
    print("healthy")
    return 0


if __name__ == "__main__":
    sys.exit(main())
