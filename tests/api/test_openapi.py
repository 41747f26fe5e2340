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


# --------------------------------------------------------------------------- what a generator sees


def test_every_operation_and_parameter_is_described(committed: dict) -> None:
    undescribed = []
    for method, path, operation in _operations(committed):
        where = f"{method} {path}"
        if not operation.get("description"):
            undescribed.append(where)
        for parameter in operation.get("parameters", []):
            if not parameter.get("description"):
                undescribed.append(f"{where} parameter {parameter['name']}")
        for content in operation.get("requestBody", {}).get("content", {}).values():
            body = _resolve(committed, content["schema"])
            for name, field in body.get("properties", {}).items():
                if not field.get("description"):
                    undescribed.append(f"{where} form field {name}")
    assert not undescribed, "no description: " + ", ".join(undescribed)


def _resolve(spec: dict, schema: dict) -> dict:
    while "$ref" in schema:
        node = spec
        for part in schema["$ref"].removeprefix("#/").split("/"):
            node = node[part]
        schema = node
    return schema


def _inline_enums(node: object, where: str = "") -> list[tuple[str, tuple]]:
    """Every ``enum`` that is not a schema component of its own, with where it is."""
    found: list[tuple[str, tuple]] = []
    if isinstance(node, dict):
        if "enum" in node:
            found.append((where, tuple(sorted(map(str, node["enum"])))))
        for key, value in node.items():
            found.extend(_inline_enums(value, f"{where}/{key}"))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            found.extend(_inline_enums(value, f"{where}/{index}"))
    return found


SHARED_ENUMS = {
    "JobStatus": {"queued", "running", "succeeded", "failed", "cancelled"},
    "ReductionKind": {"keyframes", "points", "both"},
    "ReductionMethod": {"greedy", "ilp", "exact"},
    "GraphKind": {"tfidf", "covisibility"},
    "PointWeights": {"uniform", "visibility"},
}


def test_enums_are_shared_components(committed: dict) -> None:
    """One component per enum, referenced everywhere: a generated client has one type each
    (it had six identical job-status enums when they were inlined)."""
    schemas = committed["components"]["schemas"]
    for name, values in SHARED_ENUMS.items():
        assert set(schemas[name]["enum"]) == values, name
    assert "ErrorCode" in schemas
    # Outside the components' own definitions, no enum repeats, and none repeats a component.
    component_enums = {
        tuple(sorted(map(str, schema["enum"]))) for schema in schemas.values() if "enum" in schema
    }
    spec_without_components = {k: v for k, v in committed.items() if k != "components"}
    inline = _inline_enums(spec_without_components) + [
        (f"components/{name}{where}", values)
        for name, schema in schemas.items()
        for where, values in _inline_enums({k: v for k, v in schema.items() if k != "enum"})
    ]
    values = [enum for _, enum in inline]
    assert not [w for w, e in inline if e in component_enums], inline
    assert len(values) == len(set(values)), f"inline enums repeated: {inline}"

    def ref(schema: dict) -> set[str]:
        refs = {schema.get("$ref", "")} | {
            branch.get("$ref", "") for branch in schema.get("anyOf", [])
        }
        items = schema.get("items") or {}
        refs |= {items.get("$ref", "")}
        for branch in schema.get("anyOf", []):
            refs |= {(branch.get("items") or {}).get("$ref", "")}
        return {r.rsplit("/", 1)[-1] for r in refs if r}

    uses = {
        ("DatasetOut", "status"): "JobStatus",
        ("ReductionOut", "status"): "JobStatus",
        ("EvaluationOut", "status"): "JobStatus",
        ("ReductionOut", "kind"): "ReductionKind",
        ("ReductionOut", "method"): "ReductionMethod",
        ("VersionOut", "kind"): "ReductionKind",
        ("VersionOut", "method"): "ReductionMethod",
        ("ReductionParams", "graph"): "GraphKind",
        ("ReductionParams", "weights"): "PointWeights",
        ("ErrorDetail", "code"): "ErrorCode",
        ("ReductionOut", "params"): "ReductionParams",
        ("VersionOut", "params"): "ReductionParams",
        ("ReductionResult", "statistics"): "ReductionStatistics",
        ("VersionOut", "statistics"): "ReductionStatistics",
        ("LocalizeOut", "timing_ms"): "LocalizeTiming",
    }
    for (model, field), component in uses.items():
        assert component in ref(schemas[model]["properties"][field]), f"{model}.{field}"
    for path in ("/datasets", "/reductions", "/evaluations"):
        (status,) = [
            p for p in committed["paths"][path]["get"]["parameters"] if p["name"] == "status"
        ]
        assert "JobStatus" in ref(status["schema"]), path


def test_every_error_code_the_sources_raise_is_in_the_enum() -> None:
    """A generated client's enums are closed: a code missing from ErrorCode would make it fail
    to read that error (and the server's own response models refuse it)."""
    import re

    from app.api.errors import CODE_BY_STATUS, STATUS_BY_CODE
    from schemas import ErrorCode
    from tests.backends import REPO_ROOT

    literal = re.compile(
        r"""code=["']([a-z_]+)["']|_error\(\s*["']([a-z_]+)["']|error_body\(\s*["']([a-z_]+)["']"""
        r"""|["']code["']:\s*["']([a-z_]+)["']"""
    )
    raised: set[str] = set(CODE_BY_STATUS.values()) | set(STATUS_BY_CODE)
    for folder in ("app", "workers"):
        for source in (REPO_ROOT / folder).rglob("*.py"):
            for match in literal.finditer(source.read_text()):
                raised |= {group for group in match.groups() if group}
    assert len(raised) > 20, raised
    missing = sorted(raised - {code.value for code in ErrorCode})
    assert not missing, f"add these to schemas.common.ErrorCode: {missing}"


def _parameter_names(spec: dict, operation: dict) -> set[str]:
    names = {parameter["name"] for parameter in operation.get("parameters", [])}
    for content in operation.get("requestBody", {}).get("content", {}).values():
        body = _resolve(spec, content["schema"])
        for name, field in body.get("properties", {}).items():
            names.add(name)
            nested = _resolve(spec, field) if "$ref" in field else {}
            names |= {f"{name}.{child}" for child in nested.get("properties", {})}
    return names


def test_error_examples_are_about_their_operation(committed: dict) -> None:
    """A 404, 409 or 422 example names one of the operation's own fields (path parameter,
    query, form or body field); a cancel's 409 is about the job's state."""
    for method, path, operation in _operations(committed):
        where = f"{method} {path}"
        fields = _parameter_names(committed, operation)
        for status in ("404", "409", "422"):
            if status not in operation["responses"]:
                continue
            media = operation["responses"][status]["content"]["application/json"]
            error = media["example"]["error"]
            assert error["field"] in fields, f"{where} {status} names {error['field']!r}"
        if path.endswith("/cancel"):
            conflict = operation["responses"]["409"]["content"]["application/json"]["example"]
            assert conflict["error"]["code"] == "job_finished", where
        if "404" in operation["responses"] and "job_id" in fields:
            message = operation["responses"]["404"]["content"]["application/json"]["example"]
            resource = path.split("/")[1].removesuffix("s")
            assert f"no {resource} job" in message["error"]["message"], where


def test_created_and_accepted_answers_document_location(committed: dict) -> None:
    for method, path, operation in _operations(committed):
        for status in ("201", "202"):
            if status in operation["responses"]:
                headers = operation["responses"][status].get("headers", {})
                assert "Location" in headers, f"{method} {path} {status}"


def test_downloads_are_binary_with_their_file_name(committed: dict) -> None:
    """Declared as binary of their true media type, with Content-Disposition (the client's
    generator maps the media types onto bytes: clients/python-config.yml)."""
    base = "/databases/{name}/versions/{version}"
    for path, media_type in (
        (f"{base}/archive", "application/gzip"),
        (f"{base}/preview.png", "image/png"),
    ):
        ok = committed["paths"][path]["get"]["responses"]["200"]
        assert ok["content"][media_type]["schema"] == {"type": "string", "format": "binary"}
        assert list(ok["content"]) == [media_type]
        assert "Content-Disposition" in ok["headers"], path


def test_the_spec_states_its_version_and_policy(committed: dict) -> None:
    from schemas import API_VERSION

    assert committed["info"]["version"] == API_VERSION
    major, minor, patch = (int(part) for part in API_VERSION.split("."))
    assert major >= 1
    description = committed["info"]["description"]
    assert "**Versioning**" in description and "breaking" in description
    assert "every list is newest first" in description
