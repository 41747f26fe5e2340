"""Every input has a bound, checked at the door, and the spec says so (issue 12).

Each case is one that answered 500, or 202 and then failed in the worker, or disagreed with the
committed spec: integers beyond int64, Unicode digits, unbounded or infinite core parameters,
whole-number floats, an empty list, OPTIONS.
"""

from __future__ import annotations

import json
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.openapi import OPENAPI_PATH
from schemas import SQL_INTEGER_MAX

HUGE = 298591708898029633034008920064  # beyond int64: OverflowError in the SQL driver before
SPEC = json.loads(OPENAPI_PATH.read_text())


def _error(response: Any, field: str, status: int = 422) -> str:
    assert response.status_code == status, response.text
    error = response.json()["error"]
    assert error["field"] == field, error
    return error["message"]


@pytest.mark.parametrize("path", ["/evaluations", "/reductions", "/datasets"])
@pytest.mark.parametrize("offset", [HUGE, 2**63, SQL_INTEGER_MAX + 1])
def test_offset_beyond_its_bound_is_422(client: TestClient, path: str, offset: int) -> None:
    message = _error(client.get(path, params={"offset": offset}), "offset")
    assert str(SQL_INTEGER_MAX) in message
    assert client.get(path, params={"offset": SQL_INTEGER_MAX}).status_code == 200


@pytest.mark.parametrize("suffix", ["", "/archive", "/preview.png"])
def test_path_version_beyond_its_bound_is_422(client: TestClient, suffix: str) -> None:
    _error(client.get(f"/databases/landmarks/versions/{HUGE}{suffix}"), "version")


def test_localize_version_beyond_its_bound_is_422(client: TestClient) -> None:
    response = client.post(
        "/localize",
        files={"image": ("q.jpg", b"\xff\xd8", "image/jpeg")},
        data={"database": "landmarks", "version": str(HUGE)},
    )
    _error(response, "version")


@pytest.mark.parametrize("ref", [f"lund:{HUGE}", "lund:\u00b2", "lund:\u0661", "lund:0", "lund:-1"])
def test_evaluation_versions_are_ascii_integers_in_range(client: TestClient, ref: str) -> None:
    response = client.post(
        "/evaluations",
        files={"archive": ("q.zip", b"PK", "application/zip")},
        data={"versions": ref},
    )
    assert "ASCII digits" in _error(response, "versions")


def test_evaluation_versions_may_not_be_empty_and_the_spec_says_so(client: TestClient) -> None:
    form = SPEC["components"]["schemas"]["Body_create_evaluation"]["properties"]["versions"]
    assert form["minItems"] == 1
    response = client.post("/evaluations", files={"archive": ("q.zip", b"PK", "application/zip")})
    _error(response, "versions")


def _reduction(client: TestClient, params: dict[str, Any]) -> Any:
    return client.post(
        "/reductions",
        json={"dataset_id": "no-such-dataset", "database": "x", "kind": "points", "params": params},
    )


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("cover_number", 10**30),
        ("cover_number", 1e30),
        ("min_points", 10**18),
        ("min_points", 2800493230.0),
        ("time_limit", 1e300),
        ("threshold", 1e12),
        ("slack", 1e12),
        ("cooccurrence", 1e12),
        ("grid", 9),
    ],
)
def test_core_parameters_have_upper_bounds_in_the_schema(
    client: TestClient, field: str, value: float
) -> None:
    """Refused at the door (before the dataset is looked up): a 202 means the job can run."""
    maximum = SPEC["components"]["schemas"]["ReductionParams"]["properties"][field]
    bound = maximum.get("maximum") or next(
        option["maximum"] for option in maximum["anyOf"] if "maximum" in option
    )
    assert value > bound
    message = _error(_reduction(client, {field: value}), f"params.{field}")
    assert "less than or equal to" in message


def test_spread_grid_bound_is_the_cores_and_excludes_cooccurrence(client: TestClient) -> None:
    """The schema's grid bound is the core's, and grid > 1 with a co-occurrence weight, which
    the core cannot solve, is refused at the door; grid 1 (or none) with it reaches the
    dataset lookup."""
    from app.core.pointcover import MAX_GRID

    grid = SPEC["components"]["schemas"]["ReductionParams"]["properties"]["grid"]
    assert next(option["maximum"] for option in grid["anyOf"] if "maximum" in option) == MAX_GRID
    message = _error(_reduction(client, {"grid": 3, "cooccurrence": 0.5}), "params.cooccurrence")
    assert "grid 1" in message
    for params in ({"grid": 1, "cooccurrence": 0.5}, {"cooccurrence": 0.5}, {"grid": 8}):
        response = _reduction(client, params)
        assert response.status_code == 404, response.text


@pytest.mark.parametrize("raw", ["Infinity", "-Infinity", "NaN"])
@pytest.mark.parametrize("field", ["time_limit", "mip_gap", "slack", "threshold"])
def test_core_parameters_are_finite(client: TestClient, field: str, raw: str) -> None:
    # Python's json module (and so the API) reads the JavaScript literals Infinity and NaN.
    spec = {"dataset_id": "d", "database": "x", "kind": "points", "params": {field: "RAW"}}
    body = json.dumps(spec).replace('"RAW"', raw)
    response = client.post(
        "/reductions", content=body, headers={"content-type": "application/json"}
    )
    assert "finite" in _error(response, f"params.{field}")


@pytest.mark.parametrize("value", [30.0, 2.0])
def test_whole_number_floats_are_integers_as_the_schema_says(
    client: TestClient, value: float
) -> None:
    # JSON Schema's "integer" includes 30.0: it passes validation and reaches the dataset
    # lookup (404 for the unknown dataset) instead of a 422.
    assert SPEC["components"]["schemas"]["ReductionParams"]["properties"]["min_points"]["type"] == (
        "integer"
    )
    response = _reduction(client, {"min_points": value, "cover_number": value})
    assert response.status_code == 404, response.text
    assert response.json()["error"]["field"] == "dataset_id"
    _error(_reduction(client, {"min_points": 30.5}), "params.min_points")
    _error(_reduction(client, {"min_points": True}), "params.min_points")


def test_options_lists_every_method_of_the_path(client: TestClient) -> None:
    for template, operations in SPEC["paths"].items():
        path = template.replace("{name}", "landmarks").replace("{version}", "1")
        path = path.replace("{dataset_id}", "d").replace("{job_id}", "j")
        response = client.options(path)
        assert response.status_code == 204, (path, response.text)
        expected = {method.upper() for method in operations} | {"OPTIONS"}
        assert set(response.headers["allow"].split(", ")) == expected, path
    # A method the path does not answer: 405, whose Allow header also names them all.
    response = client.delete("/reductions")
    assert response.status_code == 405
    assert set(response.headers["allow"].split(", ")) == {"GET", "POST", "OPTIONS"}
    assert response.json()["error"]["code"] == "method_not_allowed"
