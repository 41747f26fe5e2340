"""``bench/papers.py --quick`` runs end to end within the CI budget and its numbers are
internally consistent (counts add up, reductions never grow what they reduce)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BUDGET_S = 300


@pytest.fixture(scope="module")
def quick_results(shared_datasets: Path, tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("papers") / "results.json"
    started = time.monotonic()
    completed = subprocess.run(
        [
            sys.executable,
            str(REPO / "bench" / "papers.py"),
            "--quick",
            "--no-docs",
            "--results",
            str(out),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=BUDGET_S,
    )
    elapsed = time.monotonic() - started
    assert completed.returncode == 0, completed.stderr[-3000:]
    assert elapsed < BUDGET_S
    results = json.loads(out.read_text())
    results["stdout"] = completed.stdout
    return results


def _evaluations(results: dict) -> list[dict]:
    return [results["full"], *results["keyframes"]["evaluations"].values()]


def test_split_is_a_partition_fixed_by_the_seed(quick_results: dict, shared_datasets: Path) -> None:
    sys.path.insert(0, str(REPO))
    from bench.papers import place_images, split_places

    assert quick_results["split"] == split_places(
        tuple(quick_results["split"]), quick_results["seed"]
    )
    total = 0
    for place, parts in quick_results["split"].items():
        database, queries = set(parts["database"]), set(parts["queries"])
        assert not database & queries and queries
        assert database | queries == set(place_images(place))
        total += len(queries)
    assert quick_results["queries_total"] == total


def test_counts_add_up_to_the_queries(quick_results: dict) -> None:
    queries = quick_results["queries_total"]
    for evaluation in _evaluations(quick_results):
        assert evaluation["queries"] == queries
        assert (
            evaluation["correctly_localized"]
            + evaluation["wrongly_localized"]
            + evaluation["not_localized"]
            == queries
        )
        assert 0 <= evaluation["registered"] <= queries
        assert 1 <= evaluation["images"] <= quick_results["database_images"]
    for row in quick_results["points"]:
        assert 0 <= row["registered"] <= row["queries"] == queries


def test_keyframe_sizes_are_consistent(quick_results: dict) -> None:
    selections = quick_results["keyframes"]["selections"]
    assert selections
    for s in selections:
        assert s["cds"] == len(s["selected"])
        if s["method"] != "exact":  # exact reports the DS its CDS was built around
            assert s["cds"] == s["ds"] + s["con"]
        assert s["ds_lower_bound"] <= s["ds"]
        assert s["lower_bound"] <= s["cds"]
        assert s["cds"] + s["removed"] <= quick_results["database_images"]
        if "evaluation" in s:
            evaluated = quick_results["keyframes"]["evaluations"][s["evaluation"]]
            assert evaluated["images"] == s["cds"]
    for ilp in (s for s in selections if s["method"] == "ilp" and s["optimal"]):
        greedy = next(
            g
            for g in selections
            if g["method"] == "greedy"
            and (g["graph"], g["rule"], g["cover_number"])
            == (ilp["graph"], ilp["rule"], ilp["cover_number"])
        )
        assert ilp["ds"] <= greedy["ds"]


def test_both_graphs_are_reduced(quick_results: dict) -> None:
    graphs = {s["graph"] for s in quick_results["keyframes"]["selections"]}
    assert graphs == {"tfidf", "covisibility"}
    for s in quick_results["keyframes"]["selections"]:
        if s["graph"] == "covisibility":  # a number of shared points
            assert s["threshold"] >= 1 and float(s["threshold"]).is_integer()
        else:
            assert 0 < s["threshold"] <= 1


def test_kept_points_never_exceed_the_model(quick_results: dict) -> None:
    rows = quick_results["points"]
    assert rows
    for row in rows:
        assert 0 < row["kept"] <= row["model_points"]
        assert row["model_points"] == quick_results["full"]["points"]
    storage = quick_results["storage"]
    assert storage["points"] == quick_results["full"]["points"]
    assert storage["total"] > 0 and storage["per_point"]["model"] > 0


def test_markdown_has_every_table(quick_results: dict) -> None:
    text = quick_results["stdout"]
    for heading in (
        "Havlena Fig. 5",
        "Havlena Table 3",
        "Havlena Tables 1-2",
        "Park Tables 1-2",
        "Storage",
        "differ from the papers",
    ):
        assert heading in text
