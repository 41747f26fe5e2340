"""The README's examples, run as written (issue 14): the command-line section, the curl
walk-through and the Python client's example, on ../shared data, in a fresh folder laid out
like a checkout (``../shared`` beside it, ``.venv`` inside it), the walk-through and the
client against a live ``slimloc serve``.

The shell code is taken from the README's ``sh`` blocks of each section, so an example that
stops working, or an edit that breaks one, fails here. The only change made to the text is the
server's address (a free port instead of 8000, which another program may hold)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bench.load import serve
from tests.backends import REPO_ROOT

pytestmark = pytest.mark.slow

README = REPO_ROOT / "README.md"
SHELL_TIMEOUT_S = 600
# The server runs on the embedded default, whatever the environment of the test run says.
SERVER_SETTINGS = ("DATABASE_URL", "QUEUE_URL", "STORAGE_DIR", "AUTH", "WORKERS")


def readme_section_code(heading: str, language: str = "sh") -> str:
    """The ``language`` blocks of the README section titled ``heading``, in order, as one
    script."""
    text = README.read_text()
    start = text.index(f"\n## {heading}\n")
    end = text.find("\n## ", start + 1)
    section = text[start : end if end != -1 else None]
    blocks = re.findall(rf"^```{language}\n(.*?)^```", section, re.S | re.M)
    assert blocks, f"no {language} blocks under ## {heading}"
    return "\n".join(blocks)


@pytest.fixture()
def checkout(shared_datasets: Path, tmp_path: Path) -> Path:
    """A folder laid out as the README expects: ``.venv`` inside it, ``../shared`` beside it."""
    for tool in ("bash", "jq", "curl", "zip"):
        if shutil.which(tool) is None:
            pytest.skip(f"the README's examples need {tool}, which is not installed")
    root = tmp_path / "work"
    repo = root / "slimloc"
    repo.mkdir(parents=True)
    (root / "shared").symlink_to(shared_datasets.parent)
    (repo / ".venv").symlink_to(Path(sys.prefix))
    return repo


def run_script(script: str, cwd: Path, env: dict[str, str]) -> list[str]:
    """Run ``script`` with bash, stopping at the first failing command; its output lines."""
    done = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", script],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=SHELL_TIMEOUT_S,
    )
    assert done.returncode == 0, f"exit {done.returncode}\n{done.stdout}\n{done.stderr}"
    return done.stdout.splitlines()


def json_lines(lines: list[str]) -> list[dict]:
    return [json.loads(line) for line in lines if line.startswith("{")]


def test_command_line_section_runs_as_written(checkout: Path) -> None:
    script = readme_section_code("Command line")
    env = {**os.environ, "PATH": f"{Path(sys.prefix) / 'bin'}:{os.environ['PATH']}"}
    answers = json_lines(run_script(script, checkout, env))
    index, graph_keyframes, keyframes, covisible, model_points, points, *rest = answers
    localized, paper, evaluation = rest
    assert index["images"] == 12 and index["points"] > 1000
    assert graph_keyframes["selected"] and keyframes["after"]["images"] == keyframes["size"]
    assert 0 < covisible["after"]["images"] < 12
    # 20 points that every image sees would do for b = 20 alone (Park et al.'s problem); the
    # default spread grid also needs ceil(20 / 9) = 3 in each of an image's 9 cells.
    assert model_points["optimal"] and 20 < model_points["size"] < 60
    assert points["after"]["points"] == points["size"]
    assert localized["location"] == paper["location"] == "lund_door" and localized["inliers"]
    assert evaluation["queries"] == 12 and evaluation["correctly_localized"] >= 9


def admin_key(log: Path) -> str:
    """The admin key ``slimloc serve`` printed on its first start (into ``log``)."""
    key = re.search(r"slk_[A-Za-z0-9_-]{20,}", log.read_text())
    assert key, log.read_text()
    return key.group(0)


def test_curl_walk_through_runs_as_written(checkout: Path, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in SERVER_SETTINGS}
    log = tmp_path / "serve.log"
    with serve({**env, "DATA_DIR": str(tmp_path / "data")}, workers=2, log=log) as (url, _):
        script = readme_section_code("Walk-through with curl").replace("http://127.0.0.1:8000", url)
        lines = run_script(script, checkout, {**os.environ, "KEY": admin_key(log)})
        # The Python client's example, on what the walk-through left (version 2 of landmarks).
        example = readme_section_code("Python client", "python")
        example = example.replace("http://127.0.0.1:8000", url).replace("slk_...", admin_key(log))
        client = subprocess.run(
            [sys.executable, "-c", example],
            cwd=checkout,
            env={**os.environ, "PYTHONPATH": str(REPO_ROOT / "clients" / "python")},
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert client.returncode == 0, client.stderr
    printed = client.stdout.splitlines()
    assert printed[0].startswith("2 ") and printed[1] == "not_found job_id", printed
    assert (checkout / "landmarks.tar.gz").read_bytes()[:2] == b"\x1f\x8b"  # gzip
    answers = json_lines(lines)
    assert answers[0]["status"] == "queued"  # the upload's 202
    assert lines.count("succeeded") == 3  # the dataset and both reductions
    dataset = next(a for a in answers if "places" in a)
    assert dataset["images"] == 22 and dataset["points"] > 1000
    jobs = [a for a in answers if set(a) == {"method", "version", "images", "points"}]
    # Both workers run at once: whichever job publishes first gets version 1.
    assert sorted(j["method"] for j in jobs) == ["greedy", "ilp"]
    assert sorted(j["version"] for j in jobs) == [1, 2]
    localized = next(a for a in answers if "pose" in a)
    assert localized["location"] == "lund_door" and localized["pose"] is not None
    assert (checkout / "landmarks-v2.tar.gz").stat().st_size > 0
    assert (checkout / "landmarks-v2.png").read_bytes()[:4] == b"\x89PNG"
    assert lines[-2:] == ["204", "204"]
    # Every answer is short: no list of point ids (issue 14: hundreds of lines per job).
    assert max(len(line) for line in lines) < 1000
