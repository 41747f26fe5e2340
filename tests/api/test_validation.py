"""Every bad request gets the error envelope with a fitting 4xx status and names its field."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.models import Dataset, new_id, utcnow

VALID = {"dataset_id": "x", "database": "landmarks", "kind": "keyframes", "method": "greedy"}


def assert_error(response: Any, status: int, field: str | None, code: str | None = None) -> dict:
    assert response.status_code == status, response.text
    body = response.json()
    assert set(body) == {"error"}
    assert set(body["error"]) == {"code", "message", "field"}
    assert body["error"]["field"] == field, body
    assert body["error"]["message"]
    if code is not None:
        assert body["error"]["code"] == code
    return body["error"]


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"database": "Bad Name!"}, "database"),
        ({"database": ""}, "database"),
        ({"kind": "faces"}, "kind"),
        ({"method": "magic"}, "method"),
        ({"kind": "points", "method": "exact"}, "method"),
        ({"dataset_id": ""}, "dataset_id"),
        ({"surprise": 1}, "surprise"),
        ({"params": {"cover_number": 0}}, "params.cover_number"),
        ({"params": {"cover_number": 1.5}}, "params.cover_number"),
        ({"params": {"threshold": -0.1}}, "params.threshold"),
        ({"params": {"threshold": 1.5}}, "params.threshold"),
        ({"params": {"graph": "covisibility", "threshold": -1}}, "params.threshold"),
        ({"params": {"graph": "sift"}}, "params.graph"),
        ({"params": {"connect": "yes"}}, "params.connect"),
        ({"params": {"min_points": 0}}, "params.min_points"),
        ({"params": {"weights": "heavy"}}, "params.weights"),
        ({"params": {"slack": -1}}, "params.slack"),
        ({"params": {"cooccurrence": -0.5}}, "params.cooccurrence"),
        ({"params": {"time_limit": 0}}, "params.time_limit"),
        ({"params": {"mip_gap": 1.0}}, "params.mip_gap"),
        ({"params": {"mip_gap": -1e-3}}, "params.mip_gap"),
        ({"params": {"b": 20}}, "params.b"),
    ],
)
def test_reduction_fields_are_validated(
    client: TestClient, change: dict[str, Any], field: str
) -> None:
    assert_error(client.post("/reductions", json={**VALID, **change}), 422, field, "invalid_input")


@pytest.mark.parametrize("missing", ["dataset_id", "database", "kind"])
def test_required_fields(client: TestClient, missing: str) -> None:
    body = {k: v for k, v in VALID.items() if k != missing}
    error = assert_error(client.post("/reductions", json=body), 422, missing)
    assert "missing" in error["message"]


def test_malformed_json(client: TestClient) -> None:
    response = client.post(
        "/reductions", content=b"{not json", headers={"content-type": "application/json"}
    )
    assert_error(response, 422, None, "invalid_json")


def _insert_dataset(client: TestClient, *, status: str, points: int) -> str:
    with client.app.state.session_factory() as session:  # type: ignore[attr-defined]
        dataset = Dataset(
            id=new_id(),
            name="row",
            status=status,
            storage_path="/nonexistent",
            images=3,
            places=[],
            points=points,
            errors=[],
            info={},
            created_at=utcnow(),
        )
        session.add(dataset)
        session.commit()
        return dataset.id


def test_unknown_dataset_is_404(client: TestClient) -> None:
    assert_error(
        client.post("/reductions", json={**VALID, "dataset_id": new_id()}),
        404,
        "dataset_id",
        "not_found",
    )
    assert_error(client.get(f"/datasets/{new_id()}"), 404, "dataset_id", "not_found")


def test_dataset_not_indexed_is_409(client: TestClient) -> None:
    dataset_id = _insert_dataset(client, status="running", points=0)
    assert_error(
        client.post("/reductions", json={**VALID, "dataset_id": dataset_id}),
        409,
        "dataset_id",
        "dataset_not_ready",
    )


def test_points_need_a_model(client: TestClient) -> None:
    dataset_id = _insert_dataset(client, status="succeeded", points=0)
    error = assert_error(
        client.post("/reductions", json={**VALID, "dataset_id": dataset_id, "kind": "points"}),
        422,
        "kind",
    )
    assert "model" in error["message"]


def test_unknown_reduction_and_database(client: TestClient) -> None:
    """The 404 names the path parameter at fault, as the spec calls it."""
    assert_error(client.get(f"/reductions/{new_id()}"), 404, "job_id", "not_found")
    assert_error(client.post(f"/reductions/{new_id()}/cancel"), 404, "job_id", "not_found")
    assert_error(client.get("/databases/nothing-here/versions"), 404, "name", "not_found")
    assert_error(client.get("/databases/nothing-here/versions/1"), 404, "name")
    assert_error(client.get("/databases/nothing-here/versions/1/archive"), 404, "name")
    assert_error(client.delete("/databases/nothing-here"), 404, "name")
    assert_error(client.get("/evaluations/nothing-here"), 404, "job_id")
    assert_error(client.get(f"/reductions/{'x' * 65}"), 422, "job_id", "invalid_input")
    assert_error(client.get(f"/datasets/{'x' * 65}"), 422, "dataset_id", "invalid_input")
    # The localize form calls the database `database`.
    assert_error(
        client.post(
            "/localize",
            files={"image": ("q.jpg", b"\xff\xd8", "image/jpeg")},
            data={"database": "nothing-here"},
        ),
        404,
        "database",
    )
    assert_error(client.get("/databases/Bad!/versions"), 422, "name")
    assert_error(client.get("/databases/x/versions/0"), 422, "version")


@pytest.mark.parametrize(
    ("params", "field"),
    [({"status": "done"}, "status.0"), ({"limit": 0}, "limit"), ({"offset": -1}, "offset")],
)
def test_list_reductions_query_is_validated(
    client: TestClient, params: dict[str, Any], field: str
) -> None:
    assert_error(client.get("/reductions", params=params), 422, field)


def test_unknown_route_and_method(client: TestClient) -> None:
    assert_error(client.get("/nowhere"), 404, None, "not_found")
    assert_error(client.delete("/datasets"), 405, None, "method_not_allowed")


def test_localize_validation(client: TestClient) -> None:
    files = {"image": ("q.jpg", b"\xff\xd8 not really", "image/jpeg")}
    assert_error(
        client.post("/localize", files=files, data={"database": "Bad Name"}), 422, "database"
    )
    assert_error(
        client.post("/localize", files=files, data={"database": "none-such"}),
        404,
        "database",
        "not_found",
    )
    assert_error(client.post("/localize", data={"database": "x"}), 422, "image")
    assert_error(
        client.post("/localize", files=files, data={"database": "x", "verification": "homography"}),
        422,
        "verification",
    )


def test_upload_form_is_validated(client: TestClient) -> None:
    archive = {"archive": ("a.zip", b"PK\x05\x06" + bytes(18), "application/zip")}
    assert_error(client.post("/datasets", files=archive), 422, "name")
    assert_error(client.post("/datasets", data={"name": "x"}), 422, "archive")
    assert_error(
        client.post("/datasets", files=archive, data={"name": "x", "vocab_size": "3"}),
        422,
        "vocab_size",
    )


def test_health(client: TestClient) -> None:
    assert client.get("/healthz").json() == {"status": "ok"}
    ready = client.get("/readyz")
    assert ready.status_code == 200, ready.text
    checks = ready.json()["checks"]
    assert set(checks) == {"database", "queue", "storage"}
    assert all(check["ok"] for check in checks.values())
    assert "2 worker processes alive" in checks["queue"]["detail"]


def test_readyz_is_503_naming_each_unreachable_dependency(tmp_path: Path) -> None:
    from app.main import create_app
    from tests.api.conftest import make_settings

    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("storage cannot live under a file")
    settings = make_settings(
        tmp_path,
        "postgresql+psycopg://127.0.0.1:1/nothing",  # nothing listens on port 1
        queue_url="redis://127.0.0.1:1/0",
        storage_dir=not_a_folder / "artifacts",
        workers=0,
    )
    # No lifespan (no `with`): start-up would stop at the migration; /readyz must still answer.
    client = TestClient(create_app(settings), raise_server_exceptions=False)
    response = client.get("/readyz")
    assert response.status_code == 503, response.text
    body = response.json()
    assert body["status"] == "unavailable"
    assert {name: check["ok"] for name, check in body["checks"].items()} == {
        "database": False,
        "queue": False,
        "storage": False,
    }
    assert all(check["detail"] for check in body["checks"].values())
    assert client.get("/healthz").status_code == 200
