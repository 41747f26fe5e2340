"""The benchmarks' timing protocol (bench/timing.py): interleaved rounds, best of N."""

from __future__ import annotations

import time

from bench.timing import best_of, interleaved_best_of


def test_interleaved_best_of_measures_the_calls_in_alternating_rounds() -> None:
    log: list[str] = []

    def slow() -> str:  # one run lasts min_total: each measurement is a single call
        log.append("slow")
        time.sleep(0.02)
        return "slow done"

    def fast() -> str:
        log.append("fast")
        return "fast done"

    timed = interleaved_best_of({"slow": slow, "fast": fast}, repeats=3, min_total=0.02)
    assert timed["slow"].loops == 1 and timed["slow"].measurements == 3
    assert timed["fast"].loops > 1 and timed["fast"].measurements == 3
    assert timed["slow"].result == "slow done" and timed["fast"].result == "fast done"
    assert 0.02 <= timed["slow"].wall < 0.2 and timed["slow"].cpu < timed["slow"].wall
    # A warm-up and a sizing run of each first, then rounds: slow's sizing run was its first
    # measurement, so rounds 1 and 2 measure slow then a batch of fast; round 3 is fast's last.
    runs = [name[0] for name in log]
    batch = timed["fast"].loops
    assert "".join(runs) == "ssff" + ("s" + "f" * batch) * 2 + "f" * batch


def test_a_slow_call_is_measured_as_often_as_the_budget_allows() -> None:
    timing = best_of(lambda: time.sleep(0.05), repeats=5, min_total=0.01, budget=0.22)
    assert timing.measurements == 5 - 1  # budget // first run: 4 measurements in all
    timing = best_of(lambda: time.sleep(0.05), repeats=5, min_total=0.01, budget=0.01)
    assert timing.measurements == 1


def test_a_call_slower_than_the_budget_is_not_warmed_up_first() -> None:
    calls = []
    timing = best_of(lambda: calls.append(time.sleep(0.05)), repeats=5, min_total=0.01, budget=0.06)
    assert len(calls) == 1 and timing.measurements == 1 and timing.wall >= 0.05
