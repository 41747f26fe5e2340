"""Load on a live ``slimloc serve``: N concurrent HTTP clients, bounded in count and time.

Starts the server (embedded mode: SQLite by default, or a fresh PostgreSQL database on
127.0.0.1:5432), seeds it with datasets, reduction jobs and database versions, and drives
``--clients`` concurrent clients (closed loop, no think time) for ``--duration`` seconds over the
read endpoints, while a writer thread writes through the app's own job functions the way the
workers do (a transaction holding SQLite's write lock for ``--write-hold`` seconds, every
``--write-every`` seconds). With ``--localize`` it first indexes a dataset of shared photos and
publishes a keyframe version, then drives ``POST /localize`` with photos of that set.

It prints one row per client count: requests, requests per second, errors by status (or by
exception for transport failures), latency p50/p95/p99/max and the server's resident memory
(the ``slimloc serve`` process and its children) before and after. Each run also submits
``--jobs`` reductions (of a seeded dataset that has no index: each fails at once in a worker)
and waits for their end; the server's ``GET /metrics`` is scraped before and after, and a line
says whether its request counters (by method, route template and status) and job counters
(submitted, finished) moved by exactly what the benchmark sent. Every request goes to
127.0.0.1; a run stops at ``--duration`` or ``--max-requests``, whichever comes first. The
server keeps its default ``AUTH=required``: every request sends an admin key seeded in the
database, so the figures include the key check.

    python bench/load.py --clients 50 200 --duration 30
    python bench/load.py --backend postgresql --clients 50 200 --duration 30
    python bench/load.py --localize --clients 20 --duration 60
    python bench/load.py --server-root /path/to/other/checkout   # the baseline's code
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import io
import os
import platform
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
import zipfile
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

SHARED_DATASETS = REPO_ROOT.parent / "shared" / "datasets"
PG_ADMIN = "host=127.0.0.1 port=5432 dbname=postgres"


@dataclass(frozen=True)
class Call:
    """One request of a client's round: ``method`` ``path`` with httpx keyword arguments."""

    method: str
    path: str
    options: dict[str, Any] = field(default_factory=dict)


@dataclass
class LoadResult:
    clients: int
    duration_s: float
    latencies_s: list[float] = field(default_factory=list)
    errors: Counter[str] = field(default_factory=Counter)
    rss_before_bytes: int = 0
    rss_after_bytes: int = 0
    # Requests by (method, path, status: the code, or the exception of a transport failure).
    sent: Counter[tuple[str, str, str]] = field(default_factory=Counter)

    @property
    def requests(self) -> int:
        return len(self.latencies_s)

    def percentile(self, q: float) -> float:
        """The ``q``-quantile of the latencies (nearest rank), in seconds."""
        if not self.latencies_s:
            return float("nan")
        ordered = sorted(self.latencies_s)
        rank = max(0, min(len(ordered) - 1, int(round(q * len(ordered) + 0.5)) - 1))
        return ordered[rank]


def tree_rss_bytes(pid: int) -> int:
    """Resident memory of ``pid`` and all its descendants (from /proc)."""
    total = 0
    pending = [pid]
    while pending:
        current = pending.pop()
        try:
            status = Path(f"/proc/{current}/status").read_text()
            children = Path(f"/proc/{current}/task/{current}/children").read_text().split()
        except OSError:
            continue
        for line in status.splitlines():
            if line.startswith("VmRSS:"):
                total += int(line.split()[1]) * 1024
        pending.extend(int(child) for child in children)
    return total


async def _client(
    http: httpx.AsyncClient,
    calls: Sequence[Call],
    start: int,
    deadline: float,
    budget: list[int],
    result: LoadResult,
) -> None:
    index = start
    while time.monotonic() < deadline and budget[0] > 0:
        budget[0] -= 1
        call = calls[index % len(calls)]
        index += 1
        began = time.monotonic()
        try:
            response = await http.request(call.method, call.path, **call.options)
            outcome = str(response.status_code)
            if response.status_code >= 400:
                result.errors[outcome] += 1
        except httpx.HTTPError as error:
            outcome = type(error).__name__
            result.errors[outcome] += 1
        result.sent[(call.method, call.path, outcome)] += 1
        result.latencies_s.append(time.monotonic() - began)


def run_load(
    base_url: str,
    calls: Sequence[Call],
    *,
    clients: int,
    duration_s: float,
    max_requests: int = 1_000_000,
    request_timeout_s: float = 60.0,
    server_pid: int | None = None,
    headers: dict[str, str] | None = None,
    start_stride: int = 1,
) -> LoadResult:
    """``clients`` concurrent closed-loop clients, each cycling through ``calls`` (client ``i``
    starts at call ``i * start_stride``), until ``duration_s`` passes or ``max_requests`` were
    sent; every request carries ``headers`` (the API key: :func:`key_headers`)."""
    if not base_url.startswith(("http://127.0.0.1", "http://localhost")):
        raise ValueError(f"load is only driven at 127.0.0.1, not {base_url}")
    result = LoadResult(clients=clients, duration_s=duration_s)
    if server_pid is not None:
        result.rss_before_bytes = tree_rss_bytes(server_pid)

    async def drive() -> None:
        # One client per simulated user, each with its own connection, as independent users
        # are: a single shared pool cost the benchmark more CPU per request than the server
        # (7-17 ms against 5-9 ms at 50-200 clients, bench/cpu_per_request.py), so on 2 cores
        # it measured itself. Idle connections are dropped before uvicorn closes them (its
        # keep-alive is KEEP_ALIVE_S = 75 s in `slimloc serve`): reusing one the server is
        # closing fails on the client's side, an error of the benchmark, not of the server.
        limits = httpx.Limits(max_connections=1, max_keepalive_connections=1, keepalive_expiry=60)
        https = [
            httpx.AsyncClient(
                base_url=base_url, limits=limits, timeout=request_timeout_s, headers=headers
            )
            for _ in range(clients)
        ]
        try:
            deadline = time.monotonic() + duration_s
            budget = [max_requests]
            await asyncio.gather(
                *(
                    _client(http, calls, i * start_stride, deadline, budget, result)
                    for i, http in enumerate(https)
                )
            )
        finally:
            await asyncio.gather(*(http.aclose() for http in https))

    began = time.monotonic()
    asyncio.run(drive())
    result.duration_s = time.monotonic() - began
    if server_pid is not None:
        result.rss_after_bytes = tree_rss_bytes(server_pid)
    return result


class HeldWriter(threading.Thread):
    """Writes like a worker's heartbeat: every ``every_s`` a write transaction updates the
    heartbeat of the running job ``job_id`` and holds the transaction (on SQLite, the write
    lock) for ``hold_s`` before committing. ``errors`` counts failed writes."""

    def __init__(self, database_url: str, job_id: str, *, hold_s: float, every_s: float) -> None:
        super().__init__(daemon=True)
        self.database_url = database_url
        self.job_id = job_id
        self.hold_s = hold_s
        self.every_s = every_s
        self.writes = 0
        self.errors: Counter[str] = Counter()
        # Set while a write transaction is open (on SQLite: while it holds the write lock).
        self.holding = threading.Event()
        self._stop_event = threading.Event()

    def run(self) -> None:
        from sqlalchemy import update

        from app.db import make_engine, session_factory
        from app.models import Job, utcnow

        engine = make_engine(self.database_url, pool_size=1)
        make_session = session_factory(engine)
        try:
            while not self._stop_event.is_set():
                try:
                    with make_session() as session:
                        session.execute(
                            update(Job)
                            .where(Job.id == self.job_id)
                            .values(heartbeat_at=utcnow(), progress=(self.writes % 100) / 100)
                        )
                        self.holding.set()
                        self._stop_event.wait(self.hold_s)
                        session.commit()
                        self.holding.clear()
                    self.writes += 1
                except Exception as error:  # noqa: BLE001 -- counted and reported
                    self.errors[type(error).__name__] += 1
                self._stop_event.wait(self.every_s)
        finally:
            engine.dispose()

    def stop(self) -> None:
        self._stop_event.set()
        self.join(timeout=30)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def seeded_server(
    stack: contextlib.ExitStack, data_dir: Path, backend: str, *, workers: int, server_root: Path
) -> tuple[str, Any, str, subprocess.Popen[bytes]]:
    """A database for ``backend`` (SQLite in ``data_dir``, or a fresh PostgreSQL database)
    seeded by :func:`seed_rows`, and :func:`serve` on it, both closed with ``stack``:
    ``(database_url, rows, base_url, process)``."""
    if backend == "postgresql":
        database_url = stack.enter_context(postgres_database())
    else:
        database_url = f"sqlite:///{data_dir / 'slimloc.db'}"
    rows = seed_rows(database_url)
    env = {**os.environ, "DATA_DIR": str(data_dir), "DATABASE_URL": database_url}
    env.pop("QUEUE_URL", None)
    base_url, process = stack.enter_context(
        serve(env, workers=workers, log=data_dir / "serve.log", server_root=server_root)
    )
    return database_url, rows, base_url, process


@contextlib.contextmanager
def serve(
    env: dict[str, str], *, workers: int, log: Path, server_root: Path = REPO_ROOT
) -> Iterator[tuple[str, subprocess.Popen[bytes]]]:
    """``slimloc serve`` of the code in ``server_root`` on a free port of 127.0.0.1:
    yields ``(base_url, process)``; stopped with SIGTERM (then SIGKILL of its group)."""
    port = free_port()
    env = {**env, "PYTHONPATH": str(server_root), "HOST": "127.0.0.1"}
    with open(log, "ab") as out:
        process = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "serve", "--port", str(port)]
            + ["--workers", str(workers)],
            cwd=server_root,
            env=env,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    base_url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120
        while True:
            if process.poll() is not None:
                raise RuntimeError(f"slimloc serve exited: {log.read_text()[-4000:]}")
            try:
                if httpx.get(f"{base_url}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError(f"slimloc serve did not start: {log.read_text()[-4000:]}")
            time.sleep(0.2)
        yield base_url, process
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGTERM)
        try:
            process.wait(30)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGKILL)
            process.wait(10)


@contextlib.contextmanager
def postgres_database() -> Iterator[str]:
    """A fresh PostgreSQL database on 127.0.0.1:5432, dropped afterwards."""
    import psycopg

    name = f"slimloc_load_{uuid.uuid4().hex[:10]}"
    with psycopg.connect(PG_ADMIN, autocommit=True) as admin:
        admin.execute(f'CREATE DATABASE "{name}"')
    try:
        yield f"postgresql+psycopg://127.0.0.1:5432/{name}"
    finally:
        from app.db import get_engine

        get_engine.cache_clear()
        with psycopg.connect(PG_ADMIN, autocommit=True) as admin:
            admin.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


@dataclass(frozen=True)
class SeededRows:
    reduction_id: str  # a finished reduction job, for GET /reductions/{id}
    running_id: str  # a running job whose heartbeat the HeldWriter writes
    api_key: str  # an admin key: the server runs with AUTH=required, its default
    dataset_id: str  # a dataset marked indexed without an index: its reductions fail at once


def key_headers(rows: SeededRows) -> dict[str, str]:
    return {"Authorization": f"Bearer {rows.api_key}"}


def seed_rows(
    database_url: str, *, datasets: int = 20, jobs: int = 200, versions: int = 10
) -> SeededRows:
    """Rows for the read endpoints to list, one running job for the writer and an admin key
    (every request checks it, as a deployment does)."""
    from app.db import make_engine, migrate, session_factory
    from app.models import Database, Dataset, Job, Version, utcnow
    from app.services.keys import create_key

    migrate(database_url)
    engine = make_engine(database_url)
    try:
        with session_factory(engine)() as session:
            dataset_ids = []
            for number in range(datasets):
                dataset = Dataset(
                    name=f"load-{number}",
                    status="succeeded",
                    storage_path="/nonexistent",
                    images=12,
                    places=[{"name": "lund_door", "images": 12}],
                    info={"model_format": None},
                )
                session.add(dataset)
                session.flush()
                dataset_ids.append(dataset.id)
            job_ids = []
            for number in range(jobs):
                job = Job(
                    kind="reduction",
                    status="succeeded",
                    progress=1.0,
                    stage="done",
                    params={
                        "database": "load",
                        "dataset_id": dataset_ids[number % datasets],
                        "kind": "keyframes",
                        "method": "greedy",
                        "params": {"cover_number": 1},
                    },
                    dataset_id=dataset_ids[number % datasets],
                    result={"database": "load", "version": 1, "statistics": {}},
                    created_at=utcnow(),
                )
                session.add(job)
                session.flush()
                job_ids.append(job.id)
            session.add(Database(name="load"))
            for number in range(1, versions + 1):
                session.add(
                    Version(
                        name="load",
                        version=number,
                        kind="keyframes",
                        method="greedy",
                        checksum="sha256:" + "0" * 64,
                        size_bytes=1024,
                        path="/nonexistent",
                    )
                )
            running = Job(
                # A kind of its own: if recovery ever takes it (heartbeat stale between runs),
                # its end is not counted among the reductions the metrics check compares.
                kind="load.heartbeat",
                status="running",
                stage="load",
                worker="bench-load-writer",
                heartbeat_at=utcnow(),
                params={"database": "load", "kind": "keyframes", "method": "greedy"},
                created_at=utcnow(),
            )
            session.add(running)
            session.commit()
            _row, api_key = create_key(session=session, scope="admin", name="bench-load")
            return SeededRows(
                reduction_id=job_ids[0],
                running_id=running.id,
                api_key=api_key,
                dataset_id=dataset_ids[0],
            )
    finally:
        engine.dispose()


def read_calls(job_id: str) -> list[Call]:
    return [
        Call("GET", "/databases"),
        Call("GET", "/reductions"),
        Call("GET", "/datasets"),
        Call("GET", "/evaluations"),
        Call("GET", "/databases/load/versions"),
        Call("GET", f"/reductions/{job_id}"),
        Call("GET", "/databases/load/versions/3"),
    ]


def _photo_archive(image_dir: Path, place: str, names: Sequence[str]) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as archive:
        for name in names:
            archive.write(image_dir / name, f"{place}/{name}")
    return out.getvalue()


def publish_localization_version(base_url: str, headers: dict[str, str]) -> list[Call]:
    """Upload the lund_door photos, index them, publish a greedy keyframe version ``load``;
    returns ``POST /localize`` calls with four of the photos as queries."""
    image_dir = SHARED_DATASETS / "lund_door" / "images"
    if not image_dir.is_dir():
        raise SystemExit(f"{image_dir} is absent: --localize needs the shared photos")
    names = sorted(p.name for p in image_dir.iterdir() if p.suffix.lower() in (".jpg", ".png"))
    with httpx.Client(base_url=base_url, timeout=120, headers=headers) as http:
        created = http.post(
            "/datasets",
            files={"archive": ("lund.zip", _photo_archive(image_dir, "lund_door", names))},
            # 256 words are too few for 12 photos of one door: every word is in every photo, so
            # every tf-idf weight (idf = log(N / n_i)) is 0 and the graph has no edges.
            data={"name": "lund", "vocab_size": "1024"},
        )
        created.raise_for_status()
        dataset = _poll(http, f"/datasets/{created.json()['id']}")
        reduction = http.post(
            "/reductions",
            json={"dataset_id": dataset["id"], "database": "load", "kind": "keyframes"},
        )
        reduction.raise_for_status()
        _poll(http, f"/reductions/{reduction.json()['id']}")
    queries = [(name, (image_dir / name).read_bytes()) for name in names[:4]]
    return [
        Call(
            "POST",
            "/localize",
            {"files": {"image": (name, data, "image/jpeg")}, "data": {"database": "load"}},
        )
        for name, data in queries
    ]


def _poll(http: httpx.Client, url: str, timeout_s: float = 600) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while True:
        body = http.get(url).json()
        if body["status"] == "succeeded":
            return body
        if body["status"] in ("failed", "cancelled") or time.monotonic() > deadline:
            raise RuntimeError(f"{url}: {body}")
        time.sleep(0.5)


Samples = dict[tuple[str, tuple[tuple[str, str], ...]], float]


def scrape_metrics(base_url: str, headers: dict[str, str]) -> Samples | None:
    """Every sample of the server's ``GET /metrics``; None where it has none (older code)."""
    from prometheus_client.parser import text_string_to_metric_families

    response = httpx.get(f"{base_url}/metrics", headers=headers, timeout=60)
    if response.status_code != 200:
        return None
    return {
        (sample.name, tuple(sorted(sample.labels.items()))): sample.value
        for family in text_string_to_metric_families(response.text)
        for sample in family.samples
    }


class JobSender(threading.Thread):
    """Submits ``count`` reductions of ``dataset_id`` evenly over ``duration_s``, then polls
    each to its end; every request is in ``sent`` like the clients' ones."""

    def __init__(
        self, base_url: str, headers: dict[str, str], dataset_id: str, count: int, duration_s: float
    ) -> None:
        super().__init__(daemon=True)
        self.base_url, self.headers, self.dataset_id = base_url, headers, dataset_id
        self.count, self.duration_s = count, duration_s
        self.sent: Counter[tuple[str, str, str]] = Counter()
        self.statuses: Counter[str] = Counter()

    def _request(self, http: httpx.Client, method: str, path: str, **options: Any) -> Any:
        try:
            response = http.request(method, path, **options)
        except httpx.HTTPError as error:
            self.sent[(method, path, type(error).__name__)] += 1
            return None
        self.sent[(method, path, str(response.status_code))] += 1
        return response

    def run(self) -> None:
        body = {"dataset_id": self.dataset_id, "database": "loadjobs", "kind": "keyframes"}
        ids = []
        with httpx.Client(base_url=self.base_url, headers=self.headers, timeout=60) as http:
            for _ in range(self.count):
                response = self._request(http, "POST", "/reductions", json=body)
                if response is not None and response.status_code == 202:
                    ids.append(response.json()["id"])
                time.sleep(self.duration_s / max(self.count, 1))
            deadline = time.monotonic() + 120
            for job_id in ids:
                while time.monotonic() < deadline:
                    response = self._request(http, "GET", f"/reductions/{job_id}")
                    status = response.json()["status"] if response is not None else "?"
                    if status in ("succeeded", "failed", "cancelled"):
                        self.statuses[status] += 1
                        break
                    time.sleep(0.2)


def _route_of(path: str, templates: Sequence[str]) -> str | None:
    import re

    bare = path.split("?", 1)[0]
    for template in templates:
        pattern = re.sub(r"\\{[^/]+?\\}", "[^/]+", re.escape(template))
        if re.fullmatch(pattern, bare):
            return template
    return None


def metrics_check(
    before: Samples | None,
    after: Samples | None,
    sent: Counter[tuple[str, str, str]],
    jobs: JobSender | None,
) -> str:
    """One line: did the server's counters move by exactly what this run sent?"""
    if before is None or after is None:
        return "# /metrics check: the server has no /metrics"
    requests_name = "slimloc_http_request_duration_seconds_count"

    def delta(name: str, **labels: str) -> float:
        key = (name, tuple(sorted(labels.items())))
        return after.get(key, 0.0) - before.get(key, 0.0)

    # The server's series of this run, without the /metrics scrapes themselves.
    counted: Counter[tuple[str, str, str]] = Counter()
    for (name, labels), _value in after.items():
        label = dict(labels)
        if name == requests_name and label["route"] != "/metrics":
            change = delta(name, **label)
            if change:
                counted[(label["method"], label["route"], label["status"])] = int(change)
    templates = sorted({route for _method, route, _status in counted}, key=lambda t: t.count("{"))
    expected: Counter[tuple[str, str, str]] = Counter()
    transport = 0
    for (method, path, status), number in sent.items():
        if not status.isdigit():
            transport += number  # may or may not have reached the server: not compared
            continue
        expected[(method, _route_of(path, templates) or path, status)] += number
    wrong = {key: (expected[key], counted[key]) for key in expected | counted
             if expected[key] != counted[key]}  # fmt: skip
    parts = [
        f"requests sent {sum(expected.values())}, counted {sum(counted.values())} "
        + ("(every route and status equal)" if not wrong else f"MISMATCH {wrong}")
    ]
    if transport:
        parts.append(f"{transport} transport errors not compared")
    if jobs is not None:
        submitted = delta("slimloc_jobs_submitted_total", kind="reduction")
        finished = sum(
            delta("slimloc_jobs_finished_total", kind="reduction", status=status)
            for status in ("succeeded", "failed", "cancelled")
        )
        accepted = sum(n for (m, p, st), n in jobs.sent.items() if m == "POST" and st == "202")
        ended = sum(jobs.statuses.values())
        same = submitted == accepted and finished == ended
        parts.append(
            f"jobs submitted {accepted}, counted {submitted:.0f}; finished {ended} "
            f"({dict(jobs.statuses)}), counted {finished:.0f}" + ("" if same else " MISMATCH")
        )
    queued = sum(v for (n, labels), v in after.items() if n == "slimloc_jobs_unfinished"
                 and dict(labels)["status"] == "queued")  # fmt: skip
    parts.append(f"queue depth after: {queued:.0f} queued")
    return "# /metrics check: " + "; ".join(parts)


def _row(backend: str, target: str, result: LoadResult, writer: HeldWriter | None) -> str:
    errors = ", ".join(f"{key}: {count}" for key, count in sorted(result.errors.items())) or "0"
    writes = "-" if writer is None else f"{writer.writes} ({sum(writer.errors.values())} failed)"
    mib = 1024**2
    return (
        f"| {backend} | {target} | {result.clients} | {result.duration_s:.1f} | "
        f"{result.requests} | {result.requests / result.duration_s:.1f} | {errors} | "
        f"{result.percentile(0.50) * 1000:.0f} | {result.percentile(0.95) * 1000:.0f} | "
        f"{result.percentile(0.99) * 1000:.0f} | {max(result.latencies_s, default=0) * 1000:.0f} | "
        f"{result.rss_before_bytes / mib:.0f} -> {result.rss_after_bytes / mib:.0f} | {writes} |"
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--backend", choices=("sqlite", "postgresql"), default="sqlite")
    parser.add_argument("--clients", type=int, nargs="+", default=[50, 200])
    parser.add_argument("--duration", type=float, default=30.0, help="seconds per client count")
    parser.add_argument("--max-requests", type=int, default=500_000)
    parser.add_argument("--localize", action="store_true", help="drive POST /localize instead")
    parser.add_argument("--workers", type=int, default=2, help="embedded worker processes")
    parser.add_argument("--write-hold", type=float, default=0.05)
    parser.add_argument("--write-every", type=float, default=0.2)
    parser.add_argument(
        "--jobs", type=int, default=10, help="reductions submitted during each run (0: none)"
    )
    parser.add_argument(
        "--server-root", type=Path, default=REPO_ROOT, help="checkout whose code serves"
    )
    args = parser.parse_args(argv)
    if any(count < 1 or count > 1000 for count in args.clients):
        parser.error("--clients: each count must be in 1..1000")
    if not 0 < args.duration <= 600:
        parser.error("--duration: 0 < seconds <= 600")

    import tempfile

    import fastapi
    import sqlalchemy

    print(
        f"# {platform.node()}: {os.cpu_count()} CPUs, Python {platform.python_version()}, "
        f"fastapi {fastapi.__version__}, sqlalchemy {sqlalchemy.__version__}, "
        f"httpx {httpx.__version__}; server code: {args.server_root}"
    )
    print(
        "| backend | target | clients | s | requests | req/s | errors | p50 ms | p95 ms | "
        "p99 ms | max ms | server RSS MiB | writes |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    with (
        tempfile.TemporaryDirectory(prefix="slimloc-load-") as folder,
        contextlib.ExitStack() as stack,
    ):
        database_url, rows, base_url, process = seeded_server(
            stack, Path(folder), args.backend, workers=args.workers, server_root=args.server_root
        )
        if args.localize:
            calls = publish_localization_version(base_url, key_headers(rows))
            target = "POST /localize"
        else:
            calls, target = read_calls(rows.reduction_id), "GET (7 read endpoints)"
        checks = []
        for clients in args.clients:
            writer = None
            if not args.localize:
                writer = HeldWriter(
                    database_url, rows.running_id, hold_s=args.write_hold, every_s=args.write_every
                )
                writer.start()
            before = scrape_metrics(base_url, key_headers(rows))
            jobs = None
            if args.jobs > 0:
                jobs = JobSender(
                    base_url, key_headers(rows), rows.dataset_id, args.jobs, args.duration
                )
                jobs.start()
            try:
                result = run_load(
                    base_url,
                    calls,
                    clients=clients,
                    duration_s=args.duration,
                    max_requests=args.max_requests,
                    server_pid=process.pid,
                    headers=key_headers(rows),
                )
            finally:
                if jobs is not None:
                    jobs.join(180)
                if writer is not None:
                    writer.stop()
            after = scrape_metrics(base_url, key_headers(rows))
            sent = result.sent + (jobs.sent if jobs is not None else Counter())
            checks.append(f"{metrics_check(before, after, sent, jobs)} ({clients} clients)")
            print(_row(args.backend, target, result, writer), flush=True)
        for check in checks:
            print(check)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
