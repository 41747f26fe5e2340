"""A setting the environment gives that `Settings` refuses: one line per variable on stderr,
naming it and what it accepts, exit 2, nothing created. Before, `slimloc serve` (and every
command that reads the settings) died with a pydantic traceback through the server's source
files, exit 1."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.backends import REPO_ROOT


def _slimloc(tmp_path: Path, *args: str, **env: str) -> subprocess.CompletedProcess[str]:
    data_dir = tmp_path / "data"
    clean = {k: v for k, v in os.environ.items() if k not in ("DATABASE_URL", "QUEUE_URL")}
    return subprocess.run(
        [sys.executable, "-m", "app.cli", *args],
        cwd=REPO_ROOT,
        env={**clean, "DATA_DIR": str(data_dir), "PYTHONPATH": str(REPO_ROOT), **env},
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize(
    ("env", "expected"),
    [
        (
            {"READ_CACHE_BYTES": "-1"},
            "READ_CACHE_BYTES: Input should be greater than or equal to 0 (got '-1')",
        ),
        ({"WORKERS": "two"}, "WORKERS: Input should be a valid integer"),
        (
            {"STALE_AFTER_S": "1", "HEARTBEAT_INTERVAL_S": "2"},
            "STALE_AFTER_S must be larger than HEARTBEAT_INTERVAL_S (got 1.0 <= 2.0)",
        ),
    ],
)
@pytest.mark.parametrize("command", [("serve", "--port", "0"), ("keys", "list")])
def test_a_refused_setting_is_one_line_naming_it(
    tmp_path: Path, env: dict[str, str], expected: str, command: tuple[str, ...]
) -> None:
    done = _slimloc(tmp_path, *command, **env)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(f"slimloc {command[0]}: error: {expected}"), lines[0]
    assert "Traceback" not in done.stderr and str(REPO_ROOT) not in done.stderr
    assert not (tmp_path / "data").exists()  # nothing created
