"""``slimloc reduce-images``: JSON contract, ids, output file and one-line errors (exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from app.cli import main
from app.core.graph import save_similarity_npz

REPO = Path(__file__).resolve().parents[2]
FIELDS = (
    "selected",
    "size",
    "dominating_set_size",
    "connectors_added",
    "removed",
    "graph_components",
    "selected_components",
    "lower_bound",
    "optimal",
    "method",
    "cover_number",
    "runtime_s",
)


def _cycle_file(tmp_path: Path, n: int = 9) -> Path:
    lines = ["# a cycle of photos plus a self-loop, a duplicate and a pendant photo"]
    lines += [f"photo_{i:02d}.jpg photo_{(i + 1) % n:02d}.jpg 0.{5 + i % 4}" for i in range(n)]
    lines += ["photo_00.jpg photo_00.jpg 1.0", "photo_01.jpg photo_00.jpg 0.5"]
    lines += ["photo_03.jpg lonely.jpg 0.05"]
    path = tmp_path / "graph.txt"
    path.write_text("\n".join(lines) + "\n")
    return path


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["reduce-images", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize("method", ["greedy", "ilp", "exact"])
def test_json_contract(tmp_path: Path, capsys, method: str) -> None:
    path = _cycle_file(tmp_path)
    code, out, err = _run(capsys, str(path), "--method", method, "--threshold", "0.1")
    assert code == 0 and err == ""
    result = json.loads(out)
    for field in FIELDS:
        assert field in result
    assert result["method"] == method and result["cover_number"] == 1
    assert result["removed"] == ["lonely.jpg"]  # its only edge is below the threshold
    assert set(result["selected"]) <= {f"photo_{i:02d}.jpg" for i in range(9)}
    assert result["size"] == len(result["selected"])
    assert result["self_loops_ignored"] == 1 and result["duplicate_edges_ignored"] == 1
    assert result["graph_components"] == 1 and result["selected_components"] == [1]
    if method == "exact":
        assert result["optimal"] and result["size"] == 7  # a 9-cycle needs 9 - 2


def test_npz_input_and_output_file(tmp_path: Path, capsys) -> None:
    rng = np.random.default_rng(0)
    similarity = np.triu(rng.random((30, 30)), 1)
    names = [f"cam{i}" for i in range(30)]
    path = tmp_path / "similarity.npz"
    save_similarity_npz(path, sp.csr_matrix(similarity + similarity.T), names)
    output = tmp_path / "out" / "keyframes.json"
    code, out, _ = _run(
        capsys,
        str(path),
        "--threshold",
        "0.7",
        "--cover-number",
        "2",
        "--no-connect",
        "--method",
        "ilp",
        "--time-limit",
        "20",
        "--output",
        str(output),
    )
    assert code == 0 and out == ""
    result = json.loads(output.read_text())
    assert result["cover_number"] == 2 and result["connectors_added"] == 0
    assert set(result["selected"]) <= set(names)
    assert not list(output.parent.glob(".*"))


@pytest.mark.parametrize(
    ("content", "extra", "message"),
    [
        (None, [], "file not found"),
        ("", [], "empty"),
        ("a b 1\nc\n", [], "line 2"),
        ("a b -0.5\n", [], "negative"),
        ("a b high\n", [], "not a number"),
        ("a b 0.5\n", ["--cover-number", "0"], "--cover-number"),
        ("a b 0.5\n", ["--threshold", "0.9"], "leaves no edges"),
        ("a b 0.5\n", ["--time-limit", "0"], "--time-limit"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, content, extra, message) -> None:
    path = tmp_path / "graph.txt"
    if content is not None:
        path.write_text(content)
    code, out, err = _run(capsys, str(path), *extra)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and message in err


def test_console_script_stdout_is_pure_json(tmp_path: Path) -> None:
    """In a fresh process the HiGHS banner must not reach stdout."""
    path = _cycle_file(tmp_path)
    completed = subprocess.run(
        [sys.executable, "-m", "app.cli", "reduce-images", str(path), "--method", "exact"],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=120,
    )
    assert completed.returncode == 0, completed.stderr
    assert json.loads(completed.stdout)["optimal"] is True
