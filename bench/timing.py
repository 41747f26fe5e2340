"""Timing protocol shared by the benchmarks: interleaved best-of-N, CPU and wall seconds.

The machines here are shared and noisy, and a noisy spell can last longer than a whole
best-of-N of one call (measured on the 74-photo keyframe graphs: the same 3.6 us call came out
between 3.5 and 6.5 us in ten best-of-3 runs). Timing one side of a comparison after the other
lets such a spell fall on one side only. :func:`interleaved_best_of` measures the calls of a
comparison in rounds instead, one batch of each per round, so both sides see the same spells,
and keeps each call's least time (load only ever adds).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class Timing:
    """Per-call seconds of one call: the least over its measurements, and its last result."""

    wall: float
    cpu: float
    loops: int  # calls per measurement (a measurement lasts >= min_total)
    measurements: int
    result: object


def cpu_seconds() -> float:
    return time.process_time()  # CLOCK_PROCESS_CPUTIME_ID: nanoseconds, not scheduler ticks


def interleaved_best_of(
    calls: dict[str, Callable[[], object]],
    *,
    repeats: int,
    min_total: float = 0.2,
    budget: float = 120.0,
    warm_up: bool = True,
) -> dict[str, Timing]:
    """Best of ``repeats`` measurements of each call, measured in interleaved rounds.

    Each call is first run once as a warm-up (JIT or cache loads, cold caches; ``warm_up``),
    then once more, which sizes its loop: a measurement loops it until it lasts ``min_total``
    s, so microsecond calls are not timed at the clock's resolution. A warm-up slower than
    ``budget / repeats`` is that sizing run itself (such a call is measured once anyway). Then
    each round measures every call once, in the given order. A call whose sizing run already
    lasts ``min_total`` counts that run as its first measurement; one slower than
    ``budget / repeats`` is measured fewer times (at least once).
    """
    timings: dict[str, Timing] = {}
    remaining: dict[str, int] = {}
    for name, call in calls.items():
        started, cpu = time.perf_counter(), cpu_seconds()
        result = call()
        first, first_cpu = time.perf_counter() - started, cpu_seconds() - cpu
        if warm_up and first <= budget / repeats:  # a slower call is measured once anyway
            started, cpu = time.perf_counter(), cpu_seconds()
            result = call()
            first, first_cpu = time.perf_counter() - started, cpu_seconds() - cpu
        loops = max(1, math.ceil(min_total / max(first, 1e-9)))
        timing = Timing(math.inf, math.inf, loops, 0, result)
        remaining[name] = repeats
        if loops == 1:
            timing.wall, timing.cpu, timing.measurements = first, first_cpu, 1
            remaining[name] = min(repeats, max(1, int(budget // max(first, 1e-9)))) - 1
        timings[name] = timing
    while any(remaining.values()):
        for name, call in calls.items():
            if remaining[name] == 0:
                continue
            timing = timings[name]
            started, cpu = time.perf_counter(), cpu_seconds()
            for _ in range(timing.loops):
                timing.result = call()
            timing.wall = min(timing.wall, (time.perf_counter() - started) / timing.loops)
            timing.cpu = min(timing.cpu, (cpu_seconds() - cpu) / timing.loops)
            timing.measurements += 1
            remaining[name] -= 1
    return timings


def best_of(call: Callable[[], object], *, repeats: int, **options: float | bool) -> Timing:
    """:func:`interleaved_best_of` of one call."""
    return interleaved_best_of({"call": call}, repeats=repeats, **options)["call"]
