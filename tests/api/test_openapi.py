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


# --------------------------------------------------------------------------- examples


def _examples(spec: dict) -> list[tuple[str, dict, object]]:
    """Every example in the spec with the schema it illustrates: ``(where, schema, example)``.

    Schema components (``examples`` of a model, ``example(s)`` of a property), parameters,
    request bodies and responses: each media type's ``example`` / ``examples``."""
    found: list[tuple[str, dict, object]] = []

    def media(where: str, entry: dict) -> None:
        schema = entry.get("schema")
        if schema is None:
            return
        if "example" in entry:
            found.append((where, schema, entry["example"]))
        for key, example in entry.get("examples", {}).items():
            found.append((f"{where} examples.{key}", schema, example["value"]))

    def properties(where: str, schema: dict) -> None:
        for key, example in enumerate(schema.get("examples", [])):
            found.append((f"{where} examples[{key}]", schema, example))
        if "example" in schema:
            found.append((f"{where} example", schema, schema["example"]))
        for name, child in schema.get("properties", {}).items():
            properties(f"{where}.{name}", child)

    for name, schema in spec["components"]["schemas"].items():
        properties(f"components.schemas.{name}", schema)
    for method, path, operation in _operations(spec):
        where = f"{method} {path}"
        for parameter in operation.get("parameters", []):
            media(f"{where} parameter {parameter['name']}", parameter)
        for content_type, entry in operation.get("requestBody", {}).get("content", {}).items():
            media(f"{where} request {content_type}", entry)
        for status, response in operation["responses"].items():
            for content_type, entry in response.get("content", {}).items():
                media(f"{where} {status} {content_type}", entry)
    return found


def _validator(spec: dict, schema: dict):  # type: ignore[no-untyped-def]
    import jsonschema
    from referencing import Registry, Resource
    from referencing.jsonschema import DRAFT202012

    # OpenAPI 3.1 schemas are JSON Schema 2020-12; $refs point into the spec document.
    resource = Resource.from_contents(spec, default_specification=DRAFT202012)
    registry = Registry().with_resource("urn:openapi", resource)
    return jsonschema.Draft202012Validator(
        {"$ref": "urn:openapi#/$defs/x", "$defs": {"x": schema}} if False else schema,
        registry=registry,
        format_checker=jsonschema.Draft202012Validator.FORMAT_CHECKER,
    )


def _resolvable(schema: object) -> object:
    """``schema`` with its local ``#/...`` references made absolute (``urn:openapi#/...``)."""
    if isinstance(schema, dict):
        return {
            key: (
                f"urn:openapi{value}"
                if key == "$ref" and value.startswith("#")
                else _resolvable(value)
            )
            for key, value in schema.items()
        }
    if isinstance(schema, list):
        return [_resolvable(value) for value in schema]
    return schema


def test_every_example_is_valid_against_its_schema(committed: dict) -> None:
    examples = _examples(committed)
    assert len(examples) > 80, "the spec lost its examples"
    invalid = []
    for where, schema, example in examples:
        validator = _validator(committed, _resolvable(schema))
        errors = [error.message for error in validator.iter_errors(example)]
        if errors:
            invalid.append(f"{where}: {errors[0]}")
    assert not invalid, f"{len(invalid)} invalid examples:\n" + "\n".join(invalid)
