"""The whole workflow against a live `slimloc serve` (SQLite, AUTH=required, an admin key made
with `slimloc keys create`) through the generated client in clients/python ONLY: upload, poll,
reduce greedy and ILP, versions, manifest, archive and preview bytes, localize DSC_0006.JPG,
an evaluation, a cancel, and a 404, a 409 and a 422 read from the typed error.

The client is imported from clients/python (no install needed); test_generated.py checks that
it is the one openapi.json makes and that it installs."""

from __future__ import annotations

import gzip
import io
import json
import subprocess
import sys
import tarfile
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from app.config import Settings
from bench.load import serve
from tests.api.conftest import TEST_VOCAB_SIZE, jpeg
from tests.backends import REPO_ROOT, settings_env

sys.path.insert(0, str(REPO_ROOT / "clients" / "python"))

from slimloc_client import AuthenticatedClient  # noqa: E402
from slimloc_client.api.databases import (  # noqa: E402
    download_version,
    get_version,
    list_versions,
    preview_version,
)
from slimloc_client.api.datasets import create_dataset, get_dataset  # noqa: E402
from slimloc_client.api.evaluations import create_evaluation, get_evaluation  # noqa: E402
from slimloc_client.api.localize import localize  # noqa: E402
from slimloc_client.api.reductions import (  # noqa: E402
    cancel_reduction,
    create_reduction,
    get_reduction,
)
from slimloc_client.models import (  # noqa: E402
    BodyCreateDataset,
    BodyCreateEvaluation,
    BodyLocalize,
    DatasetOut,
    ErrorCode,
    ErrorResponse,
    EvaluationOut,
    JobStatus,
    LocalizeOut,
    ReductionCreate,
    ReductionKind,
    ReductionMethod,
    ReductionOut,
    ReductionParams,
    VersionList,
    VersionOut,
)
from slimloc_client.types import File  # noqa: E402

pytestmark = pytest.mark.slow

FINISHED = (JobStatus.SUCCEEDED, JobStatus.FAILED, JobStatus.CANCELLED)
WAIT_S = 240.0
QUERY = "DSC_0006.JPG"


@pytest.fixture(scope="module")
def server_settings(tmp_path_factory: pytest.TempPathFactory) -> Settings:
    root = tmp_path_factory.mktemp("client")
    # One worker: jobs run one after the other, so a job queued behind two is still queued
    # when it is cancelled (a deterministic cancel).
    return Settings(data_dir=root / "data", workers=1, heartbeat_interval_s=0.5)


@pytest.fixture(scope="module")
def admin_key(server_settings: Settings) -> str:
    """`slimloc keys create --scope admin`, as an operator would."""
    run = subprocess.run(
        [sys.executable, "-m", "app.cli", "keys", "create", "--scope", "admin", "--name", "client"],
        cwd=REPO_ROOT,
        env=settings_env(server_settings),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)["key"]


@pytest.fixture(scope="module")
def live_server(server_settings: Settings, admin_key: str) -> Iterator[str]:
    """`slimloc serve` on a free port of 127.0.0.1 with its embedded worker."""
    log = server_settings.data_dir.parent / "serve.log"
    with serve(settings_env(server_settings), workers=1, log=log) as (base_url, _process):
        yield base_url


@pytest.fixture(scope="module")
def client(live_server: str, admin_key: str) -> Iterator[AuthenticatedClient]:
    with AuthenticatedClient(base_url=live_server, token=admin_key, timeout=120.0) as api:
        yield api


def _poll(fetch: Any, job_id: str, client: AuthenticatedClient) -> Any:
    """``fetch.sync`` (a generated GET of a job or dataset) until its status is final."""
    deadline = time.monotonic() + WAIT_S
    while True:
        job = fetch.sync(job_id, client=client)
        assert not isinstance(job, ErrorResponse), job
        if job.status in FINISHED:
            return job
        assert time.monotonic() < deadline, f"{job_id} still {job.status}"
        time.sleep(0.3)


def _reduce(client: AuthenticatedClient, dataset_id: str, method: ReductionMethod) -> ReductionOut:
    queued = create_reduction.sync_detailed(
        client=client,
        body=ReductionCreate(
            dataset_id=dataset_id,
            database="landmarks",
            kind=ReductionKind.KEYFRAMES,
            method=method,
            params=ReductionParams(cover_number=1, time_limit=30.0),
        ),
    )
    assert queued.status_code == 202, queued.content
    assert isinstance(queued.parsed, ReductionOut)
    assert queued.headers["location"] == f"/reductions/{queued.parsed.id}"
    return queued.parsed


def _query_archive(shared: Path) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as archive:
        archive.writestr(
            f"queries/lund_door/{QUERY}", jpeg(shared / "lund_door" / "images" / QUERY)
        )
    return out.getvalue()


def test_the_whole_workflow_through_the_generated_client(
    client: AuthenticatedClient, dataset_archive: bytes, shared_datasets: Path
) -> None:
    # Upload and index (a small vocabulary and working size keep it quick).
    created = create_dataset.sync_detailed(
        client=client,
        body=BodyCreateDataset(
            archive=File(io.BytesIO(dataset_archive), "landmarks.zip", "application/zip"),
            name="landmarks",
            vocab_size=TEST_VOCAB_SIZE,
            max_size=800,
        ),
    )
    assert created.status_code == 201, created.content
    dataset = created.parsed
    assert isinstance(dataset, DatasetOut) and dataset.status == JobStatus.QUEUED
    assert created.headers["location"] == f"/datasets/{dataset.id}"
    indexed = _poll(get_dataset, dataset.id, client)
    assert indexed.status == JobStatus.SUCCEEDED, indexed.errors
    assert {place.name for place in indexed.places} == {"lund_door", "sacre_coeur"}

    # Two reductions, and a third cancelled while it waits behind them (one worker).
    greedy = _reduce(client, dataset.id, ReductionMethod.GREEDY)
    ilp = _reduce(client, dataset.id, ReductionMethod.ILP)
    doomed = _reduce(client, dataset.id, ReductionMethod.GREEDY)
    cancel = cancel_reduction.sync_detailed(doomed.id, client=client)
    assert cancel.status_code == 202 and cancel.headers["location"] == f"/reductions/{doomed.id}"
    cancelled = cancel.parsed
    assert isinstance(cancelled, ReductionOut), cancelled
    assert cancelled.status == JobStatus.CANCELLED
    assert cancelled.error is not None and cancelled.error.code == ErrorCode.CANCELLED
    again = cancel_reduction.sync(doomed.id, client=client)
    assert isinstance(again, ErrorResponse)
    assert again.error.code == ErrorCode.JOB_FINISHED and again.error.field == "job_id"

    done = {
        method: _poll(get_reduction, job.id, client)
        for method, job in (("greedy", greedy), ("ilp", ilp))
    }
    for method, job in done.items():
        assert job.status == JobStatus.SUCCEEDED, (method, job.error)
        statistics = job.result.statistics
        assert statistics.after.images <= statistics.before.images
        assert job.params.cover_number == 1
    assert done["ilp"].result.statistics.optimal is True
    assert done["ilp"].result.statistics.lower_bound <= done["ilp"].result.statistics.after.images

    # Versions: newest first, the manifest typed, the downloads as bytes.
    versions = list_versions.sync("landmarks", client=client)
    assert isinstance(versions, VersionList)
    numbers = [item.version for item in versions.items]
    published = [done["ilp"].result.version, done["greedy"].result.version]
    assert numbers == sorted(numbers, reverse=True) == published
    latest, oldest = numbers[0], numbers[-1]
    manifest = get_version.sync("landmarks", latest, client=client)
    assert isinstance(manifest, VersionOut)
    assert manifest.kind == ReductionKind.KEYFRAMES and manifest.method == ReductionMethod.ILP
    assert manifest.statistics.after.images == done["ilp"].result.statistics.after.images
    archive = download_version.sync_detailed("landmarks", latest, client=client)
    assert archive.status_code == 200
    assert archive.headers["content-disposition"] == (
        f'attachment; filename="landmarks-v{latest}.tar.gz"'
    )
    payload = archive.parsed.payload.read()
    with tarfile.open(fileobj=io.BytesIO(gzip.decompress(payload))) as tar:
        assert f"landmarks-v{latest}/version.json" in tar.getnames()
    preview = preview_version.sync_detailed("landmarks", latest, client=client)
    assert preview.headers["content-disposition"] == (f'inline; filename="landmarks-v{latest}.png"')
    assert preview.parsed.payload.read().startswith(b"\x89PNG\r\n\x1a\n")

    # Localize a photo of the dataset against the latest version.
    photo = (shared_datasets / "lund_door" / "images" / QUERY).read_bytes()
    answer = localize.sync(
        client=client,
        body=BodyLocalize(image=File(io.BytesIO(photo), QUERY, "image/jpeg"), database="landmarks"),
    )
    assert isinstance(answer, LocalizeOut), answer
    assert answer.location == "lund_door" and answer.version == latest
    assert answer.match is not None and answer.match.inliers >= 15
    assert answer.timing_ms.total > 0

    # An evaluation of the greedy version on the query.
    queued = create_evaluation.sync_detailed(
        client=client,
        body=BodyCreateEvaluation(
            archive=File(io.BytesIO(_query_archive(shared_datasets)), "q.zip", "application/zip"),
            versions=[f"landmarks:{oldest}"],
        ),
    )
    assert queued.status_code == 202, queued.content
    assert isinstance(queued.parsed, EvaluationOut)
    assert queued.headers["location"] == f"/evaluations/{queued.parsed.id}"
    evaluation = _poll(get_evaluation, queued.parsed.id, client)
    assert evaluation.status == JobStatus.SUCCEEDED, evaluation.error
    (measured,) = evaluation.result.evaluations
    assert measured.queries == 1 and measured.correctly_localized == 1

    # Errors come back typed: a 404 and a 422, each naming its field.
    missing = get_reduction.sync("no-such-job", client=client)
    assert isinstance(missing, ErrorResponse)
    assert missing.error.code == ErrorCode.NOT_FOUND and missing.error.field == "job_id"
    invalid = create_reduction.sync(
        client=client,
        body=ReductionCreate(
            dataset_id=dataset.id,
            database="landmarks",
            kind=ReductionKind.KEYFRAMES,
            params=ReductionParams(cover_number=0),
        ),
    )
    assert isinstance(invalid, ErrorResponse)
    assert invalid.error.code == ErrorCode.INVALID_INPUT
    assert invalid.error.field == "params.cover_number"
