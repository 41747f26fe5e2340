"""openapi.json is committed, served, and good enough to generate a client from."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

from app.openapi import OPENAPI_PATH, build_spec

REGENERATE = "regenerate it with `.venv/bin/python -m app.openapi` and commit it"


@pytest.fixture(scope="module")
def committed() -> dict:
    assert OPENAPI_PATH.is_file(), f"{OPENAPI_PATH} is missing: {REGENERATE}"
    return json.loads(OPENAPI_PATH.read_text())


def test_committed_spec_matches_the_app(committed: dict) -> None:
    assert build_spec() == committed, f"openapi.json differs from the app's spec: {REGENERATE}"


def test_served_spec_is_the_committed_one(client: TestClient, committed: dict) -> None:
    assert client.get("/openapi.json").json() == committed


def _operations(spec: dict) -> list[tuple[str, str, dict]]:
    return [
        (method.upper(), path, operation)
        for path, item in spec["paths"].items()
        for method, operation in item.items()
    ]


def test_every_operation_is_documented(committed: dict) -> None:
    operations = _operations(committed)
    ids = [operation["operationId"] for _, _, operation in operations]
    assert len(ids) == len(set(ids)), "operationIds must be unique"
    known_tags = {tag["name"] for tag in committed["tags"]}
    for method, path, operation in operations:
        where = f"{method} {path}"
        assert operation.get("tags") and set(operation["tags"]) <= known_tags, where
        assert operation.get("summary"), where
        errors = {code: r for code, r in operation["responses"].items() if code[0] in "45"}
        assert errors, f"{where} documents no error response"
        for code, response in errors.items():
            schema = response["content"]["application/json"]["schema"]["$ref"]
            expected = "ReadyOut" if (path, code) == ("/readyz", "503") else "ErrorResponse"
            assert schema.endswith(f"/{expected}"), f"{where} {code}: {schema}"
            assert "example" in response["content"]["application/json"], f"{where} {code}"
        success = [r for code, r in operation["responses"].items() if code[0] == "2"]
        assert len(success) == 1, where
        if "204" in operation["responses"]:
            assert "content" not in success[0], f"{where}: 204 has no body"
            continue
        has_example = any("example" in media for media in success[0]["content"].values())
        body = operation.get("requestBody", {}).get("content", {})
        has_example = has_example or any(
            "example" in media or "examples" in media for media in body.values()
        )
        assert has_example, f"{where} has no example"
    # The framework's own validation error shape must not leak in: errors have one shape.
    assert "HTTPValidationError" not in committed["components"]["schemas"]


def test_error_envelope_schema(committed: dict) -> None:
    schemas = committed["components"]["schemas"]
    assert schemas["ErrorResponse"]["required"] == ["error"]
    assert set(schemas["ErrorDetail"]["properties"]) == {"code", "message", "field"}


def test_every_operation_but_the_probes_needs_a_bearer_key(committed: dict) -> None:
    """A generated client sends the key: bearer scheme, `security` and 401/403 per operation."""
    assert committed["components"]["securitySchemes"] == {
        "bearer": {
            "type": "http",
            "scheme": "bearer",
            "description": committed["components"]["securitySchemes"]["bearer"]["description"],
        }
    }
    for method, path, operation in _operations(committed):
        where = f"{method} {path}"
        if path in ("/healthz", "/readyz"):
            assert "security" not in operation, where
            continue
        assert operation.get("security") == [{"bearer": []}], where
        assert {"401", "403"} <= set(operation["responses"]), where
        for code in ("401", "403"):
            example = operation["responses"][code]["content"]["application/json"]["example"]
            assert example["error"]["code"] == {"401": "unauthorized", "403": "forbidden"}[code]
