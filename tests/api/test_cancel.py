"""POST /reductions/{id}/cancel: a queued job is cancelled at once, a finished one is 409."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.models import Dataset, new_id, utcnow
from tests.api.conftest import admin_client, make_settings


@pytest.fixture(scope="module")
def idle_client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    """An app without worker processes: its jobs stay queued until cancelled."""
    data_dir: Path = tmp_path_factory.mktemp("api-idle")
    settings = make_settings(data_dir, f"sqlite:///{data_dir / 'slimloc.db'}", workers=0)
    with admin_client(settings) as client:
        yield client


def test_cancel_a_queued_reduction(idle_client: TestClient) -> None:
    with idle_client.app.state.session_factory() as session:  # type: ignore[attr-defined]
        dataset = Dataset(
            id=new_id(),
            name="indexed",
            status="succeeded",
            storage_path="/nowhere",
            database_path="/nowhere/database",
            images=3,
            places=[],
            points=10,
            errors=[],
            info={},
            created_at=utcnow(),
        )
        session.add(dataset)
        session.commit()
    job = idle_client.post(
        "/reductions",
        json={"dataset_id": dataset.id, "database": "d", "kind": "points", "method": "ilp"},
    ).json()
    assert job["status"] == "queued"
    assert job["params"]["min_points"] == 20 and job["params"]["time_limit"] == 60.0

    cancelled = idle_client.post(f"/reductions/{job['id']}/cancel")
    assert cancelled.status_code == 202, cancelled.text
    body = cancelled.json()
    assert (body["status"], body["cancel_requested"]) == ("cancelled", True)
    assert body["error"]["code"] == "cancelled"
    assert idle_client.get(f"/reductions/{job['id']}").json()["status"] == "cancelled"
    listed = idle_client.get("/reductions", params={"status": "cancelled"}).json()
    assert [item["id"] for item in listed["items"]] == [job["id"]]

    again = idle_client.post(f"/reductions/{job['id']}/cancel")
    assert again.status_code == 409
    assert again.json()["error"]["code"] == "job_finished"


def test_cancel_a_finished_reduction_is_409(
    client: TestClient, reductions: dict[tuple[str, str], dict[str, Any]]
) -> None:
    job = reductions[("keyframes", "greedy")]
    response = client.post(f"/reductions/{job['id']}/cancel")
    assert response.status_code == 409
    assert response.json()["error"] == {
        "code": "job_finished",
        "message": f"reduction {job['id']!r} already succeeded; only queued or running jobs can "
        "be cancelled",
        "field": "job_id",
    }
    assert client.get(f"/reductions/{job['id']}").json()["status"] == "succeeded"
