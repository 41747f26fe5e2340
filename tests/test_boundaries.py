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


REPO = CORE.parents[1]


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, at the top or inside a function (lazy imports count: a
    cycle through a function-level import is still a cycle)."""
    package = _module_name(path).rsplit(".", 1)[0] if path.name != "__init__.py" else None
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = (package or _module_name(path)).split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return found


def _layer_graph() -> dict[str, set[str]]:
    """Import edges between the modules of the job layer: services, jobs, queue, store, workers."""
    paths = [
        *sorted((REPO / "app" / "services").glob("*.py")),
        REPO / "app" / "jobs.py",
        REPO / "app" / "queue.py",
        REPO / "app" / "store.py",
        *sorted((REPO / "workers").glob("*.py")),
    ]
    modules = {_module_name(path): path for path in paths}
    return {
        name: {target for target in _imports(path) if target in modules and target != name}
        for name, path in modules.items()
    }


def test_services_jobs_and_queue_never_import_the_workers() -> None:
    """The job state machine (app.jobs) and the queue interface (app.queue) sit below the
    services and the workers; the services and the API call them, never the workers' code."""
    offenders = []
    for path in [
        *sorted((REPO / "app" / "services").glob("*.py")),
        *sorted((REPO / "app" / "api").glob("*.py")),
        REPO / "app" / "jobs.py",
        REPO / "app" / "queue.py",
    ]:
        for name in sorted(_imports(path)):
            upward = name.split(".")[0] == "workers"
            if path.name in ("jobs.py", "queue.py") and path.parent.name == "app":
                upward |= name.startswith(("app.services", "app.api"))
            if path.name == "queue.py" and path.parent.name == "app":
                upward |= name == "app.jobs" or name.startswith("app.jobs.")
            if upward:
                offenders.append(f"{path.relative_to(REPO)}: {name}")
    assert offenders == []


def test_job_layer_has_no_import_cycle() -> None:
    graph = _layer_graph()
    cycles: list[list[str]] = []
    state: dict[str, str] = {}

    def visit(node: str, trail: list[str]) -> None:
        state[node] = "open"
        for target in sorted(graph[node]):
            if state.get(target) == "open":
                cycles.append([*trail[trail.index(target) :], target])
            elif target not in state:
                visit(target, [*trail, target])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert cycles == []
