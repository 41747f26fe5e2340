"""Prometheus metrics of the service: what each process records and what ``GET /metrics`` shows.

Metrics (all prefixed ``slimloc_``):

- ``http_request_duration_seconds{method, route, status}`` (histogram): every HTTP request, by
  its route template (``/reductions/{job_id}``, not the raw path; ``<unmatched>`` for a path no
  route knows), so its ``_count`` is the request counter.
- ``jobs_submitted_total{kind}``: jobs created, counted when their transaction commits.
- ``jobs_finished_total{kind, status}``: jobs that reached succeeded, failed or cancelled
  (counted by whichever process wrote the end: a worker, the API for a queued job's cancel,
  recovery for a job whose attempts ran out).
- ``job_duration_seconds{kind, status}`` (histogram): ``finished_at - started_at`` of the run
  that finished the job (jobs cancelled before they started have none).
- ``solver_gap_ratio{kind, method}`` (histogram): ``(objective - lower_bound) / objective`` of a
  succeeded reduction whose solver proved a lower bound (0 = proven optimal).
- ``localize_stage_seconds{stage}`` (histogram): the stages of ``POST /localize``
  (``features``, ``retrieval``, ``verification``, ``pose``, ``total``), from the core's
  ``timing_ms``.
- ``read_cache_answers_total{result}``: ``GET`` answers of the cached read operations
  (app.api.read_cache): ``hit`` (from memory), ``shared`` (the answer another request was
  building at the same state), ``miss`` (built by the endpoint).
- ``jobs_unfinished{kind, status}`` (gauge): queued and running jobs, read from the job table
  when scraped (:func:`render`).

Several processes write them: ``slimloc serve`` and its embedded worker processes, or the
consumer processes of one ``slimloc worker``. prometheus-client's multiprocess mode adds them
up: each process writes its values to files in ``PROMETHEUS_MULTIPROC_DIR``, which the entry
points (:func:`app.cli.service.use_metrics_dir`) set before ``prometheus_client`` is first
imported (it chooses its storage at import) and empty (a previous run's files would be counted
again). Without it (a test's in-process app) the values live in the process.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterable, Mapping
from datetime import datetime
from typing import Any

from prometheus_client import (
    CONTENT_TYPE_LATEST,
    REGISTRY,
    CollectorRegistry,
    Counter,
    Histogram,
    generate_latest,
)
from prometheus_client.core import GaugeMetricFamily
from prometheus_client.multiprocess import MultiProcessCollector

logger = logging.getLogger(__name__)

MULTIPROC_ENV = "PROMETHEUS_MULTIPROC_DIR"

REQUEST_SECONDS = Histogram(
    "slimloc_http_request_duration_seconds",
    "HTTP request latency by route template, method and status.",
    ["method", "route", "status"],
)
JOBS_SUBMITTED = Counter("slimloc_jobs_submitted", "Jobs created, by kind.", ["kind"])
JOBS_FINISHED = Counter(
    "slimloc_jobs_finished", "Jobs that reached a final status.", ["kind", "status"]
)
JOB_SECONDS = Histogram(
    "slimloc_job_duration_seconds",
    "Duration of the run that finished a job (finished_at - started_at).",
    ["kind", "status"],
    buckets=(0.5, 1, 2.5, 5, 10, 30, 60, 120, 300, 600, 1800, 3600, 7200, float("inf")),
)
SOLVER_GAP = Histogram(
    "slimloc_solver_gap_ratio",
    "Relative gap (objective - lower_bound) / objective of succeeded reductions.",
    ["kind", "method"],
    buckets=(0.0, 0.001, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, float("inf")),
)
LOCALIZE_STAGE_SECONDS = Histogram(
    "slimloc_localize_stage_seconds",
    "POST /localize time per stage (features, retrieval, verification, pose, total).",
    ["stage"],
    buckets=(0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, float("inf")),
)

READ_CACHE_ANSWERS = Counter(
    "slimloc_read_cache_answers",
    "Answers of the cached read operations: hit, shared (another request's) or miss.",
    ["result"],
)


def multiprocess_dir() -> str | None:
    """The multiprocess folder this process writes to, or None (in-process values)."""
    return os.environ.get(MULTIPROC_ENV) or None


def _safely(record: Callable[[], None]) -> None:
    # A metric must never fail what it measures (a full disk under the multiprocess folder).
    try:
        record()
    except Exception:
        logger.exception("recording a metric failed")


def job_submitted(kind: str) -> None:
    _safely(lambda: JOBS_SUBMITTED.labels(kind=kind).inc())


def solver_gap(statistics: Mapping[str, Any] | None) -> float | None:
    """``(objective - lower_bound) / objective`` of a reduction's statistics (its last stage:
    ``points`` when it has one, else ``keyframes``), or None without a proven bound."""
    if not statistics:
        return None
    stage = statistics.get("points") or statistics.get("keyframes") or {}
    bound = statistics.get("lower_bound")
    objective = stage.get("objective", stage.get("size"))
    if bound is None or objective is None:
        return None
    objective, bound = float(objective), float(bound)
    if objective <= 0:
        return 0.0
    return max(objective - bound, 0.0) / objective


def job_finished(
    *,
    kind: str,
    status: str,
    started_at: datetime | None,
    finished_at: datetime | None,
    result: Mapping[str, Any] | None = None,
) -> None:
    """Count a job's end, its duration and, for a succeeded reduction, its solver gap."""

    def record() -> None:
        JOBS_FINISHED.labels(kind=kind, status=status).inc()
        if started_at is not None and finished_at is not None:
            seconds = max((finished_at - started_at).total_seconds(), 0.0)
            JOB_SECONDS.labels(kind=kind, status=status).observe(seconds)
        statistics = (result or {}).get("statistics")
        gap = solver_gap(statistics) if status == "succeeded" and kind == "reduction" else None
        if gap is not None:
            SOLVER_GAP.labels(
                kind=str(statistics.get("kind")), method=str(statistics.get("method"))
            ).observe(gap)

    _safely(record)


def localize_timings(timing_ms: Mapping[str, float]) -> None:
    """Observe the stage times (milliseconds) of one localization."""

    def record() -> None:
        for stage, milliseconds in timing_ms.items():
            LOCALIZE_STAGE_SECONDS.labels(stage=stage).observe(float(milliseconds) / 1000.0)

    _safely(record)


def request_served(*, method: str, route: str, status: int, seconds: float) -> None:
    _safely(
        lambda: REQUEST_SECONDS.labels(method=method, route=route, status=str(status)).observe(
            seconds
        )
    )


def read_cache_answered(result: str) -> None:
    _safely(lambda: READ_CACHE_ANSWERS.labels(result=result).inc())


class _UnfinishedJobs:
    """``slimloc_jobs_unfinished{kind, status}`` from ``count()`` (rows by (kind, status)) at
    collection time; queued and running are always present, 0 when empty."""

    def __init__(self, count: Callable[[], Mapping[tuple[str, str], int]]) -> None:
        self._count = count

    def collect(self) -> Iterable[GaugeMetricFamily]:
        family = GaugeMetricFamily(
            "slimloc_jobs_unfinished",
            "Queued and running jobs in the job table, read when scraped.",
            labels=["kind", "status"],
        )
        counts = dict(self._count())
        for status in ("queued", "running"):
            if not any(key[1] == status for key in counts):
                counts[("", status)] = 0
        for (kind, status), value in sorted(counts.items()):
            family.add_metric([kind, status], value)
        yield family


def render(count_unfinished: Callable[[], Mapping[tuple[str, str], int]]) -> tuple[bytes, str]:
    """The text exposition of every process's metrics plus the job table's queue depth:
    ``(body, content type)``."""
    folder = multiprocess_dir()
    if folder is not None:
        registry = CollectorRegistry()
        MultiProcessCollector(registry, path=folder)
    else:
        registry = REGISTRY
    queue = CollectorRegistry(auto_describe=False)
    queue.register(_UnfinishedJobs(count_unfinished))  # type: ignore[arg-type]
    return generate_latest(registry) + generate_latest(queue), CONTENT_TYPE_LATEST
