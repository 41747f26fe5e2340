"""Write the OpenAPI spec the app serves to ``openapi.json`` (``python -m app.openapi``).

The committed file is the contract clients are generated from; ``tests/api/test_openapi.py``
fails when it differs from what the app serves, so regenerate it with this module whenever an
endpoint or schema changes. The spec does not depend on settings.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from fastapi import FastAPI

OPENAPI_PATH = Path(__file__).resolve().parents[1] / "openapi.json"

API_DESCRIPTION = """\
Every error answers `{"error": {"code", "message", "field"}}` with a 4xx status that fits (401 \
no or bad API key, 403 wrong scope or owner, 404 unknown resource, 409 wrong state, 413 too \
large, 422 invalid input naming the field, 429 a per-key limit with `Retry-After`); `code` is \
one of `ErrorCode`, `field` the request's name for what was wrong (a body field such as \
`params.cover_number`, a form field, a query or path parameter such as `job_id`). Every \
operation but /healthz and /readyz needs `Authorization: Bearer <key>`.

**Lists**: every list is newest first: datasets and jobs (reductions, evaluations), paged; a \
database's versions (the first is the latest) and the databases, unpaged. A 201 or 202 \
answer has a `Location` header: the URL path of what it created, to poll.

**Versioning**: `info.version` is the version of this contract (semantic versioning). Within \
a major version changes are additive: new operations, new optional request fields, new \
response fields (clients ignore fields they do not know). Anything else is breaking and bumps \
the major version: removing or renaming a path, parameter or field, changing a type, a \
default, a status or a list's order, making a request field required, and adding a value to \
an enum (generated clients treat enums as closed). The previous major version stays served \
under a `/v<major>` prefix for at least one release after a breaking change. See docs/api.md.
"""


def _resolve(spec: dict[str, Any], schema: dict[str, Any]) -> dict[str, Any]:
    while "$ref" in schema:
        node: Any = spec
        for part in schema["$ref"].removeprefix("#/").split("/"):
            node = node[part]
        schema = node
    return schema


def _accepts_null(spec: dict[str, Any], schema: dict[str, Any]) -> bool:
    schema = _resolve(spec, schema)
    kind = schema.get("type")
    if kind == "null" or (isinstance(kind, list) and "null" in kind):
        return True
    return any(_accepts_null(spec, branch) for branch in schema.get("anyOf", []))


def _restore_nulls(spec: dict[str, Any], schema: dict[str, Any], example: Any) -> None:
    """Put back into ``example`` the nulls FastAPI dropped: a required property that is
    missing and whose schema accepts null was null as written. Nothing else is invented."""
    schema = _resolve(spec, schema)
    branches = [schema, *(_resolve(spec, b) for b in schema.get("anyOf", []))]
    if isinstance(example, dict):
        for branch in branches:
            properties = branch.get("properties", {})
            for name in branch.get("required", []):
                missing = name not in example and name in properties
                if missing and _accepts_null(spec, properties[name]):
                    example[name] = None
            for name, value in example.items():
                child = properties.get(name, branch.get("additionalProperties"))
                if isinstance(child, dict):
                    _restore_nulls(spec, child, value)
    elif isinstance(example, list):
        for branch in branches:
            if isinstance(branch.get("items"), dict):
                for value in example:
                    _restore_nulls(spec, branch["items"], value)


def _restore_examples(spec: dict[str, Any]) -> dict[str, Any]:
    """The examples with their nulls. FastAPI encodes the spec without None values
    (``exclude_none``): the ``"error": null`` of a job and the ``"result": null`` of a queued
    one would be gone from their examples, which would then fail their own schemas."""
    for schema in spec.get("components", {}).get("schemas", {}).values():
        for example in schema.get("examples", []):
            _restore_nulls(spec, schema, example)
    for item in spec.get("paths", {}).values():
        for operation in item.values():
            media_types = [
                *operation.get("requestBody", {}).get("content", {}).values(),
                *(
                    media
                    for response in operation.get("responses", {}).values()
                    for media in response.get("content", {}).values()
                ),
            ]
            for media in media_types:
                if "schema" not in media:
                    continue
                if "example" in media:
                    _restore_nulls(spec, media["schema"], media["example"])
                for named in media.get("examples", {}).values():
                    _restore_nulls(spec, media["schema"], named.get("value"))
    return spec


def install_openapi(application: FastAPI) -> None:
    """Serve the spec with its examples' nulls (:func:`_restore_examples`)."""
    generate = application.openapi

    def openapi() -> dict[str, Any]:
        if application.openapi_schema is None:
            application.openapi_schema = _restore_examples(generate())
        return application.openapi_schema

    application.openapi = openapi  # type: ignore[method-assign]


def build_spec() -> dict[str, Any]:
    from app.config import Settings
    from app.main import create_app

    # An in-memory database: building the spec touches no file and starts no worker.
    return create_app(Settings(database_url="sqlite://", workers=0)).openapi()


def render(spec: dict[str, Any]) -> str:
    return json.dumps(spec, indent=2, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=OPENAPI_PATH)
    args = parser.parse_args(argv)
    args.output.write_text(render(build_spec()))
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
