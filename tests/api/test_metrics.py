"""GET /metrics: who may read it, what it counts, and that the counts add up.

The first tests use an in-process app without worker processes (its metrics live in the test
process, so they compare before/after deltas). The last one runs a real `slimloc serve` with its
embedded worker processes, where the jobs' metrics are written by other processes
(prometheus-client's multiprocess mode): a user's whole workflow over HTTP, then every counter
is checked against what the test sent, and the server's JSON log against the ids it handed out.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient
from prometheus_client.parser import text_string_to_metric_families

from app import jobs
from app.api.observability import UNMATCHED_ROUTE
from app.cli.service import use_metrics_dir
from app.db import migrate
from app.main import create_app
from app.metrics import solver_gap
from app.services.keys import create_key
from tests.api.conftest import TEST_VOCAB_SIZE, jpeg, make_settings
from tests.backends import REPO_ROOT, settings_env

Samples = dict[tuple[str, tuple[tuple[str, str], ...]], float]


def samples(text: str) -> Samples:
    """Every sample of a text exposition: ``(name, sorted labels) -> value``."""
    found: Samples = {}
    for family in text_string_to_metric_families(text):
        for sample in family.samples:
            found[(sample.name, tuple(sorted(sample.labels.items())))] = sample.value
    return found


def value(found: Samples, name: str, **labels: str) -> float:
    return found.get((name, tuple(sorted(labels.items()))), 0.0)


def requests(found: Samples, method: str, route: str, status: int) -> float:
    return value(
        found,
        "slimloc_http_request_duration_seconds_count",
        method=method,
        route=route,
        status=str(status),
    )


def spec_template(spec: dict[str, Any], method: str, path: str) -> str:
    """The spec's path template that ``method path`` falls under (the metrics' route label),
    so these tests name no path parameter themselves."""
    for template, operations in spec["paths"].items():
        pattern = re.sub(r"\\\{[^/]+?\\\}", "[^/]+", re.escape(template))
        if method.lower() in operations and re.fullmatch(pattern, path):
            return template
    raise AssertionError(f"no operation {method} {path} in the spec")


@pytest.fixture(scope="module")
def quiet_app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[TestClient, str]]:
    """An app with no worker processes (jobs stay queued) and a read key."""
    data_dir = tmp_path_factory.mktemp("metrics")
    settings = make_settings(
        data_dir, f"sqlite:///{data_dir / 'slimloc.db'}", workers=0, max_upload_bytes=1000
    )
    with TestClient(create_app(settings)) as client:
        with client.app.state.session_factory() as session:  # type: ignore[attr-defined]
            _row, read_key = create_key(session=session, scope="read", name="scraper")
        yield client, read_key


def scrape(client: TestClient, key: str) -> Samples:
    response = client.get("/metrics", headers={"Authorization": f"Bearer {key}"})
    assert response.status_code == 200, response.text
    assert response.headers["content-type"].startswith("text/plain")
    return samples(response.text)


def test_metrics_need_a_read_key_unless_public(
    quiet_app: tuple[TestClient, str], tmp_path: Path
) -> None:
    client, read_key = quiet_app
    assert client.get("/metrics").status_code == 401
    bad = client.get("/metrics", headers={"Authorization": "Bearer nope"})
    assert bad.status_code == 401
    assert bad.json()["error"]["code"] == "unauthorized"
    scrape(client, read_key)
    settings = make_settings(
        tmp_path, f"sqlite:///{tmp_path / 'slimloc.db'}", workers=0, metrics_public=True
    )
    with TestClient(create_app(settings)) as public:
        assert public.get("/metrics").status_code == 200
    assert "/metrics" not in client.get("/openapi.json").json()["paths"]


def test_requests_are_counted_by_route_template_not_by_path(
    quiet_app: tuple[TestClient, str],
) -> None:
    client, read_key = quiet_app
    headers = {"Authorization": f"Bearer {read_key}"}
    before = scrape(client, read_key)
    unknown = [str(uuid.uuid4()) for _ in range(3)]
    for job_id in unknown:
        assert client.get(f"/reductions/{job_id}", headers=headers).status_code == 404
    assert client.get("/no/such/page").status_code == 404
    assert client.get("/healthz").status_code == 200
    assert client.delete("/healthz").status_code == 405
    assert client.get("/web/style.css").status_code == 200
    # Refused by the body limit before any route ran: still labelled by its route.
    too_big = client.post("/datasets", content=b"x" * (2 * 1024**2), headers=headers)
    assert too_big.status_code == 413
    after = scrape(client, read_key)

    def delta(method: str, route: str, status: int) -> float:
        return requests(after, method, route, status) - requests(before, method, route, status)

    spec = client.get("/openapi.json").json()
    assert delta("GET", spec_template(spec, "GET", f"/reductions/{unknown[0]}"), 404) == 3
    assert delta("GET", UNMATCHED_ROUTE, 404) == 1
    assert delta("GET", "/healthz", 200) == 1
    assert delta("DELETE", "/healthz", 405) == 1
    assert delta("GET", "/web/{path}", 200) == 1
    assert delta("POST", "/datasets", 413) == 1
    assert delta("GET", "/metrics", 200) == 1  # the first scrape (a scrape counts after itself)
    labels = {dict(key[1]).get("route") for key in after}
    assert not any(job_id in str(labels) for job_id in unknown)  # one series, whatever the id


def test_jobs_counted_once_committed_and_queue_depth_read_from_the_table(
    quiet_app: tuple[TestClient, str],
) -> None:
    client, read_key = quiet_app
    kind = f"test.m{uuid.uuid4().hex[:6]}"
    before = scrape(client, read_key)
    make_session = client.app.state.session_factory  # type: ignore[attr-defined]
    with make_session() as session:
        created = [
            jobs.create_job(session=session, kind=kind, params={}, enqueue=False).id
            for _ in range(3)
        ]
        session.commit()
        jobs.create_job(session=session, kind=kind, params={}, enqueue=False)
        session.rollback()  # never submitted: not counted
        job = jobs.get_job(session=session, job_id=created[0])
        assert job is not None
        jobs.request_cancel(session=session, job=job)
        session.commit()
    after = scrape(client, read_key)
    submitted = "slimloc_jobs_submitted_total"
    assert value(after, submitted, kind=kind) - value(before, submitted, kind=kind) == 3
    finished = value(after, "slimloc_jobs_finished_total", kind=kind, status="cancelled")
    assert finished == 1
    # Cancelled before it ran: no duration to observe.
    assert value(after, "slimloc_job_duration_seconds_count", kind=kind, status="cancelled") == 0
    assert value(after, "slimloc_jobs_unfinished", kind=kind, status="queued") == 2
    assert value(after, "slimloc_jobs_unfinished", kind="", status="running") == 0


def test_solver_gap_of_reduction_statistics() -> None:
    keyframes = {"kind": "keyframes", "method": "ilp", "lower_bound": 4, "keyframes": {"size": 5}}
    assert solver_gap(keyframes) == pytest.approx(0.2)
    points = {
        "kind": "both",
        "method": "ilp",
        "lower_bound": 50.0,
        "keyframes": {"size": 3},
        "points": {"objective": 50.0, "size": 50},
    }
    assert solver_gap(points) == 0.0  # the last stage (points) decides: proven optimal
    assert solver_gap({"lower_bound": None, "keyframes": {"size": 5}}) is None
    assert solver_gap(None) is None


def test_metrics_folder_is_emptied_at_start(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("PROMETHEUS_MULTIPROC_DIR", raising=False)
    folder = tmp_path / "metrics" / "serve"
    folder.mkdir(parents=True)
    (folder / "counter_4242.db").write_bytes(b"a previous run's counts")
    (folder / "notes.txt").write_text("not ours")
    assert use_metrics_dir(folder) == folder.resolve()
    assert os.environ["PROMETHEUS_MULTIPROC_DIR"] == str(folder.resolve())
    assert sorted(p.name for p in folder.iterdir()) == ["notes.txt"]


# ------------------------------------------------------------------------------ live server


def _free_port() -> int:
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Sent:
    """The requests the test sent, by (method, route template, status); ``spec`` gives the
    templates (/metrics and /openapi.json are their own)."""

    def __init__(self) -> None:
        self.counts: dict[tuple[str, str, int], int] = {}
        self.spec: dict[str, Any] = {"paths": {}}

    def add(self, response: httpx.Response) -> httpx.Response:
        method, path = response.request.method, response.request.url.path
        route = path if path in ("/metrics", "/openapi.json") else None
        key = (method, route or spec_template(self.spec, method, path), response.status_code)
        self.counts[key] = self.counts.get(key, 0) + 1
        return response


def _poll(http: httpx.Client, sent: Sent, url: str) -> dict[str, Any]:
    deadline = time.monotonic() + 240
    while True:
        body = sent.add(http.get(url)).json()
        if body["status"] in ("succeeded", "failed", "cancelled"):
            return body
        assert time.monotonic() < deadline, body
        time.sleep(0.3)


@pytest.mark.slow
def test_live_counters_add_up_to_what_was_sent(
    tmp_path: Path, dataset_archive: bytes, shared_datasets: Path
) -> None:
    settings = make_settings(tmp_path / "data", f"sqlite:///{tmp_path / 'data' / 'slimloc.db'}")
    migrate(settings.database_url)
    from app.db import get_engine, session_factory

    with session_factory(get_engine(settings.database_url))() as session:
        _row, admin = create_key(session=session, scope="admin", name="operator")
        _row, reader = create_key(session=session, scope="read", name="prometheus")
    port = _free_port()
    log = tmp_path / "serve.log"
    env = {**settings_env(settings), "LOG_FORMAT": "json"}
    server = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers", "2"],
        cwd=REPO_ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=open(log, "wb"),  # noqa: SIM115 -- owned by the child
        start_new_session=True,
    )
    sent = Sent()
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 90
        while True:
            assert server.poll() is None, log.read_text()
            try:
                healthz = httpx.get(f"{base}/healthz", timeout=1)
                sent.counts[("GET", "/healthz", healthz.status_code)] = (
                    sent.counts.get(("GET", "/healthz", healthz.status_code), 0) + 1
                )
                if healthz.is_success:
                    break
            except httpx.HTTPError:
                pass  # not listening yet: never reached the server
            assert time.monotonic() < deadline, log.read_text()
            time.sleep(0.2)
        with httpx.Client(
            base_url=base, timeout=120, headers={"Authorization": f"Bearer {admin}"}
        ) as http:
            sent.spec = sent.add(http.get("/openapi.json")).json()
            sent.add(http.get("/metrics", headers={"Authorization": ""}))
            created = sent.add(
                http.post(
                    "/datasets",
                    files={"archive": ("landmarks.zip", dataset_archive, "application/zip")},
                    data={"name": "landmarks", "vocab_size": str(TEST_VOCAB_SIZE)},
                ),
            )
            assert created.status_code == 201, created.text
            dataset_id = created.json()["id"]
            dataset = _poll(http, sent, f"/datasets/{dataset_id}")
            assert dataset["status"] == "succeeded", dataset
            reductions = {}
            for method in ("greedy", "ilp"):
                queued = sent.add(
                    http.post(
                        "/reductions",
                        json={
                            "dataset_id": dataset_id,
                            "database": "landmarks",
                            "kind": "keyframes",
                            "method": method,
                            # The job's own deadline: the ILP stops with its bound by then.
                            "params": {"cover_number": 1, "time_limit": 5},
                        },
                    ),
                )
                assert queued.status_code == 202, queued.text
                reductions[method] = queued.json()["id"]
            for method, job_id in reductions.items():
                body = _poll(http, sent, f"/reductions/{job_id}")
                assert body["status"] == "succeeded", (method, body)
            photo = jpeg(shared_datasets / "lund_door" / "images" / "DSC_0006.JPG", 1000)
            localized = sent.add(
                http.post(
                    "/localize",
                    files={"image": ("query.jpg", photo, "image/jpeg")},
                    data={"database": "landmarks"},
                    headers={"X-Request-ID": "metrics-test-localize"},
                ),
            )
            assert localized.status_code == 200, localized.text
            assert localized.headers["X-Request-ID"] == "metrics-test-localize"
            scraped = httpx.get(
                f"{base}/metrics", headers={"Authorization": f"Bearer {reader}"}, timeout=30
            )
            assert scraped.status_code == 200, scraped.text
            found = samples(scraped.text)

        for (method, route, status), count in sent.counts.items():
            assert requests(found, method, route, status) == count, (method, route, status)
        counted = sum(
            v for (name, _), v in found.items() if name.endswith("request_duration_seconds_count")
        )
        assert counted == sum(sent.counts.values())  # nothing else was counted
        assert value(found, "slimloc_jobs_submitted_total", kind="index") == 1
        assert value(found, "slimloc_jobs_submitted_total", kind="reduction") == 2
        # Finished in the worker processes, read back through the shared metrics folder.
        finished = "slimloc_jobs_finished_total"
        assert value(found, finished, kind="index", status="succeeded") == 1
        assert value(found, finished, kind="reduction", status="succeeded") == 2
        duration = "slimloc_job_duration_seconds_count"
        assert value(found, duration, kind="reduction", status="succeeded") == 2
        assert value(found, "slimloc_job_duration_seconds_sum", kind="index", status="succeeded")
        gap = "slimloc_solver_gap_ratio_count"
        assert value(found, gap, kind="keyframes", method="ilp") == 1
        for stage in ("features", "retrieval", "verification", "pose", "total"):
            assert value(found, "slimloc_localize_stage_seconds_count", stage=stage) == 1, stage
        for status in ("queued", "running"):
            assert value(found, "slimloc_jobs_unfinished", kind="", status=status) == 0

        os.kill(server.pid, signal.SIGTERM)
        assert server.wait(60) == 0
    finally:
        if server.poll() is None:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait(10)
    text = log.read_text(errors="replace")
    assert "Traceback" not in text, text[-3000:]
    records = [json.loads(line) for line in text.splitlines() if line.startswith("{")]
    assert records and all({"time", "level", "logger", "message"} <= set(r) for r in records)
    assert any(r.get("request_id") == "metrics-test-localize" for r in records)
    job_records = [r for r in records if r.get("job_id") == reductions["ilp"]]
    assert job_records and all(r["process"] != server.pid for r in job_records)  # a worker's
    assert any("stopped (SIGTERM)" in r["message"] for r in records)
