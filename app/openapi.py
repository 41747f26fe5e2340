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

OPENAPI_PATH = Path(__file__).resolve().parents[1] / "openapi.json"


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
