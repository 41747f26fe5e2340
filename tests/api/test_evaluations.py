"""POST /evaluations on each backend, with real worker processes: two published versions
compared on uploaded query photos with a ground truth; versions are never modified; bad input
gets a 4xx naming what was wrong."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.store import content_checksum
from tests.api.conftest import jpeg, poll

LUND_QUERIES = ["DSC_0002.JPG", "DSC_0010.JPG"]
SACRE_QUERY = "02928139_3448003521.jpg"  # one of the dataset's sacre_coeur photos


def _query_archive(shared: Path, *, ground_truth: str | None = "lund", rename=None) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as archive:
        lund = shared / "lund_door" / "images"
        for name in LUND_QUERIES:
            archive.writestr(f"queries/lund_door/{name}", jpeg(lund / name))
        sacre = shared / "sacre_coeur" / "images"
        archive.writestr(f"queries/sacre_coeur/{SACRE_QUERY}", jpeg(sacre / SACRE_QUERY, 640))
        if ground_truth == "lund":
            truth = shared / "lund_door" / "colmap_ground_truth"
            for name in ("cameras.txt", "images.txt", "points3D.txt"):
                text = (truth / name).read_text()
                if rename is not None and name == "images.txt":
                    text = rename(text)
                archive.writestr(f"queries/ground_truth/{name}", text)
    return out.getvalue()


def _versions(reductions: dict[tuple[str, str], dict[str, Any]]) -> tuple[int, int]:
    points = reductions[("points", "greedy")]
    keyframes = reductions[("keyframes", "ilp")]
    assert points["status"] == keyframes["status"] == "succeeded"
    return points["result"]["version"], keyframes["result"]["version"]


def _version_dir(client: TestClient, version: int) -> Path:
    store = client.app.state.store  # type: ignore[attr-defined]
    return store.version_path("landmarks", version)


def test_evaluation_compares_versions_and_never_modifies_them(
    client: TestClient, reductions: dict, shared_datasets: Path
) -> None:
    points_version, keyframes_version = _versions(reductions)
    before = {
        v: content_checksum(_version_dir(client, v), exclude=())
        for v in (points_version, keyframes_version)
    }
    response = client.post(
        "/evaluations",
        files={"archive": ("queries.zip", _query_archive(shared_datasets), "application/zip")},
        data={"versions": f"landmarks:{points_version},landmarks:{keyframes_version}"},
    )
    assert response.status_code == 202, response.text
    queued = response.json()
    assert queued["queries"] == 3 and queued["ground_truth"] is True
    assert sorted(queued["places"]) == ["lund_door", "sacre_coeur"]
    body = poll(client, f"/evaluations/{queued['id']}")
    assert body["status"] == "succeeded", body["error"]
    evaluations = body["result"]["evaluations"]
    assert [e["version"] for e in evaluations] == [points_version, keyframes_version]
    for evaluation in evaluations:
        assert (
            evaluation["correctly_localized"]
            + evaluation["wrongly_localized"]
            + evaluation["not_localized"]
            + evaluation["localized_unlabelled"]
            == 3
        )
        assert evaluation["size"]["images"] >= 1 and evaluation["size"]["bytes"] > 0
        assert evaluation["timing_ms"]["total"]["p50"] > 0
        assert len(evaluation["per_query"]) == 3
    # The points version keeps every image: the queries are dataset photos, all recognized.
    full_images = evaluations[0]
    assert full_images["correctly_localized"] == 3
    assert full_images["registered"] >= 1
    # Only the lund queries have a ground truth; their errors are those of a real localization.
    assert 1 <= full_images["with_ground_truth"] <= 2
    assert full_images["alignment"]["images"] >= 3
    assert full_images["position_error"]["median"] < 0.3
    assert full_images["rotation_error_deg"]["median"] < 1.0
    after = {v: content_checksum(_version_dir(client, v), exclude=()) for v in before}
    assert after == before
    listed = client.get("/evaluations").json()
    assert queued["id"] in [item["id"] for item in listed["items"]]


def _leftovers(client: TestClient) -> dict[str, set[str]]:
    root = client.app.state.store.root  # type: ignore[attr-defined]
    return {
        folder: {p.name for p in (root / folder).iterdir()} if (root / folder).is_dir() else set()
        for folder in (".staging", "evaluations")
    }


@pytest.mark.parametrize(
    ("member", "message"),
    [
        ("queries/notes/", "no photos"),
        # Uploads keep only what the product reads (issue 12): the stray file is named.
        ("queries/notes/readme.txt", "'queries/notes/readme.txt'"),
    ],
)
def test_query_archive_without_photos_is_422(
    client: TestClient, reductions: dict, member: str, message: str
) -> None:
    points_version, _ = _versions(reductions)
    before = _leftovers(client)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as archive:
        archive.writestr(member, "" if member.endswith("/") else "no photos here")
    response = client.post(
        "/evaluations",
        files={"archive": ("queries.zip", out.getvalue(), "application/zip")},
        data={"versions": f"landmarks:{points_version}"},
    )
    assert response.status_code == 422, response.text
    error = response.json()["error"]
    assert error["field"] == "archive" and message in error["message"]
    assert _leftovers(client) == before  # a rejected upload leaves nothing behind


def test_ground_truth_with_other_names_is_422(
    client: TestClient, reductions: dict, shared_datasets: Path
) -> None:
    points_version, _ = _versions(reductions)
    before = _leftovers(client)
    archive = _query_archive(shared_datasets, rename=lambda text: text.replace("DSC_", "IMG_"))
    response = client.post(
        "/evaluations",
        files={"archive": ("queries.zip", archive, "application/zip")},
        data={"versions": f"landmarks:{points_version}"},
    )
    assert response.status_code == 422, response.text
    error = response.json()["error"]
    assert error["code"] == "ground_truth_mismatch" and "IMG_" in error["message"]
    assert _leftovers(client) == before


# The form field is `versions`, whichever part of an entry is unknown (the message says which).
@pytest.mark.parametrize(
    ("versions", "status", "field"),
    [
        ("landmarks:999", 404, "versions"),
        ("nosuchdb:1", 404, "versions"),
        ("landmarks:zero", 422, "versions"),
    ],
)
def test_unknown_or_malformed_versions(
    client: TestClient,
    reductions: dict,
    shared_datasets: Path,
    versions: str,
    status: int,
    field: str,
) -> None:
    response = client.post(
        "/evaluations",
        files={
            "archive": (
                "queries.zip",
                _query_archive(shared_datasets, ground_truth=None),
                "application/zip",
            )
        },
        data={"versions": versions},
    )
    assert response.status_code == status, response.text
    assert response.json()["error"]["field"] == field


def test_unknown_evaluation_is_404(client: TestClient) -> None:
    response = client.get("/evaluations/no-such-job")
    assert response.status_code == 404
    assert response.json()["error"]["field"] == "job_id"
