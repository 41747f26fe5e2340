"""clients/python is what clients/regenerate.sh makes of the committed openapi.json (with the
pinned openapi-python-client, printing no warning), and it installs as a package."""

from __future__ import annotations

import filecmp
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.backends import REPO_ROOT

CLIENT = REPO_ROOT / "clients" / "python"
REGENERATE = REPO_ROOT / "clients" / "regenerate.sh"
STALE = "clients/python is stale: run clients/regenerate.sh and commit it"
# What building or using the package leaves beside it (its .gitignore): not part of the client.
BUILD_OUTPUTS = ("__pycache__", ".pytest_cache", "build", "dist", "*.egg-info")


def _tree_differences(left: Path, right: Path) -> list[str]:
    """Relative paths that differ between two trees (only on one side, or other content)."""
    differences: list[str] = []

    def walk(comparison: filecmp.dircmp, prefix: str) -> None:
        differences.extend(
            f"{prefix}{name}" for name in comparison.left_only + comparison.right_only
        )
        # shallow=False: compare contents, not sizes and times.
        _, mismatch, errors = filecmp.cmpfiles(
            comparison.left, comparison.right, comparison.common_files, shallow=False
        )
        differences.extend(f"{prefix}{name}" for name in mismatch + errors)
        for name, sub in comparison.subdirs.items():
            walk(sub, f"{prefix}{name}/")

    ignored = [
        path.name
        for pattern in BUILD_OUTPUTS
        for tree in (left, right)
        for path in tree.glob(pattern)
    ] + list(BUILD_OUTPUTS)
    walk(filecmp.dircmp(left, right, ignore=ignored), "")
    return sorted(differences)


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    pytest.importorskip("openapi_python_client", reason="pip install -e '.[test]'")
    output = tmp_path_factory.mktemp("client") / "python"
    run = subprocess.run(
        ["bash", str(REGENERATE), str(output)],
        env={"PATH": "/usr/bin:/bin", "PYTHON": sys.executable},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    return output, run.stdout + run.stderr


def test_the_generator_prints_no_warning(regenerated: tuple[Path, str]) -> None:
    _, printed = regenerated
    assert "warning" not in printed.lower(), printed
    assert "error" not in printed.lower(), printed


def test_the_committed_client_is_the_generated_one(regenerated: tuple[Path, str]) -> None:
    output, _ = regenerated
    assert CLIENT.is_dir(), STALE
    differences = _tree_differences(CLIENT, output)
    assert not differences, f"{STALE}; differs: {', '.join(differences[:20])}"


def test_the_client_installs_as_slimloc_client(tmp_path: Path) -> None:
    """`pip install ./clients/python` (of a copy: a build writes build/ and *.egg-info beside
    the sources; into a target folder, without its dependencies, which the project's own
    install already has): the package is slimloc-client, it imports as slimloc_client."""
    source = tmp_path / "python"
    shutil.copytree(CLIENT, source, ignore=shutil.ignore_patterns(*BUILD_OUTPUTS))
    target = tmp_path / "site"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--target",
            str(target),
            str(source),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert [path.name for path in target.glob("slimloc_client-*.dist-info")]
    probe = subprocess.run(
        [sys.executable, "-c", "import slimloc_client; print(slimloc_client.__file__)"],
        env={"PYTHONPATH": str(target)},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert probe.returncode == 0, probe.stderr
    assert probe.stdout.strip().startswith(str(target))
