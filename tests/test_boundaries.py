"""The cores stay pure: app/core imports no web, database or queue framework."""

from __future__ import annotations

import ast
from pathlib import Path

FORBIDDEN = {"fastapi", "starlette", "sqlalchemy", "dramatiq", "alembic", "schemas", "workers"}
CORE = Path(__file__).resolve().parents[1] / "app" / "core"


def test_core_imports_no_framework() -> None:
    offenders = []
    for path in sorted(CORE.rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            for name in names:
                if name.split(".")[0] in FORBIDDEN or name.startswith("app.api"):
                    offenders.append(f"{path.name}: {name}")
    assert offenders == []
