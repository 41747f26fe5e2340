"""``reduce-images DB_DIR`` / ``reduce-points DB_DIR`` with ``--write-db`` (issue 4).

A synthetic box scene with a model from the known geometry (no SfM, no ../shared) is indexed;
the reduced databases written by the CLI are checked against the definitions: every image keeps
k selected neighbours in the database graph, every image still sees min(b, visible) kept points,
and the reduced database still localizes a query photo.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from app.core.database import IndexConfig, LocalizationDatabase, build_database, is_database_dir
from app.core.localize import Localizer
from app.core.plots import render_database_preview
from app.core.pointcover import visibility_matrix
from app.core.sfm_io import write_colmap_model
from tests.synthetic_scenes import box_scene, orbit_views, scene_model, write_views


@pytest.fixture(scope="module")
def box_database(tmp_path_factory) -> tuple[Path, list[Path]]:
    root = tmp_path_factory.mktemp("box")
    faces = box_scene(1)
    views = orbit_views(8, spread_deg=70)
    paths = write_views(faces, views, root / "db")
    queries = write_views(faces, orbit_views(2, spread_deg=30, offset=2.0), root / "q", prefix="q")
    write_colmap_model(scene_model(faces, views, [p.name for p in paths]), root / "model")
    config = IndexConfig(vocab_size=500, max_size=640, max_features=1500)
    database = build_database(
        [root / "db"], root / "index", model_path=root / "model", config=config
    )
    return database, queries


def _run(argv: list[str], capsys) -> tuple[int, dict | None, str]:
    code = main(argv)
    captured = capsys.readouterr()
    return code, (json.loads(captured.out) if code == 0 else None), captured.err


def test_reduce_images_writes_a_keyframe_database(box_database, tmp_path, capsys) -> None:
    source, queries = box_database
    out = tmp_path / "keyframes"
    code, result, _ = _run(
        [
            "reduce-images",
            str(source),
            "--cover-number",
            "1",
            "--method",
            "ilp",
            "--write-db",
            str(out),
        ],
        capsys,
    )
    assert code == 0
    reduced = LocalizationDatabase.open(out)
    # The keyframes, and the images no keyframe can cover, which a database reduction keeps as
    # their own keyframes (docs/keyframes.md). Whether the threshold isolates one depends on
    # the rendered views' features: on one machine none, on another view_07.
    kept = result["selected"] + result["removed"]
    assert sorted(reduced.image_names) == sorted(kept)
    assert result["kept_uncoverable"] == len(result["removed"])
    assert result["after"]["images"] == result["kept_images"] == len(kept)
    assert len(kept) < result["before"]["images"]
    graph = LocalizationDatabase.open(source).similarity_graph()
    selected = np.isin(np.array(graph.ids), result["selected"])
    removed = np.isin(np.array(graph.ids), result["removed"])
    coverage = graph.adjacency.astype(bool).astype(int) @ selected.astype(int)
    assert np.all(coverage[~removed] >= 1)  # a total dominating set of the database graph
    # Same selection as the graph path (no --write-db) and as the exported graph.npz.
    code, plain, _ = _run(["reduce-images", str(source), "--method", "ilp"], capsys)
    assert code == 0 and plain["selected"] == result["selected"]
    answer = Localizer(reduced).localize(queries[0])
    assert answer["match"] is not None and answer["match"]["image"] in kept


def test_reduce_points_writes_a_point_database(box_database, tmp_path, capsys) -> None:
    source, queries = box_database
    out = tmp_path / "points"
    code, result, _ = _run(
        [
            "reduce-points",
            str(source),
            "--min-points",
            "30",
            "--method",
            "ilp",
            "--write-db",
            str(out),
        ],
        capsys,
    )
    assert code == 0
    full = LocalizationDatabase.open(source).model
    reduced = LocalizationDatabase.open(out)
    assert sorted(reduced.model.point_ids.tolist()) == sorted(result["selected_points"])
    assert result["size"] < result["points_total"] == full.num_points
    # Every image still sees min(b, visible) kept points.
    visibility, _ = visibility_matrix(full)
    kept = np.isin(full.point_ids, result["selected_points"]).astype(int)
    seen = visibility.astype(int) @ kept
    visible = np.asarray(visibility.sum(axis=1)).ravel()
    assert np.all(seen >= np.minimum(30, visible))
    answer = Localizer(reduced).localize(queries[0])
    assert answer["pose"] is not None and answer["pose"]["inliers"] >= 12


def test_write_db_errors_name_the_option(box_database, tmp_path, capsys) -> None:
    source, _ = box_database
    existing = tmp_path / "exists"
    existing.mkdir()
    (existing / "notes.txt").write_text("not a database")
    cases = [
        (["reduce-images", str(source), "--write-db", str(existing)], "--write-db"),
        (["reduce-images", str(source), "--write-db", str(source)], "--write-db"),
        (["reduce-images", str(tmp_path), "--write-db", str(tmp_path / "x")], "--write-db"),
        (
            [
                "reduce-points",
                str(source),
                "--write-db",
                str(tmp_path / "y"),
                "--keep-images",
                str(existing),
            ],
            "--keep-images",
        ),
    ]
    for argv, option in cases:
        code, _, err = _run(argv, capsys)
        assert code == 2, argv
        assert option in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()
    assert (existing / "notes.txt").exists() and is_database_dir(source)


def test_write_db_replaces_a_database_as_index_output_does(box_database, tmp_path, capsys):
    # Issue 14: `--write-db` refused an existing folder while `index --output` replaced one,
    # so the README's command-line chain could not be run twice.
    source, _ = box_database
    out = tmp_path / "keyframes"
    argv = ["reduce-images", str(source), "--method", "greedy", "--write-db", str(out)]
    first_code, first, _ = _run(argv, capsys)
    second_code, second, err = _run(
        [*argv[:-2], "--cover-number", "2", "--write-db", str(out)], capsys
    )
    assert (first_code, second_code) == (0, 0), err
    assert second["after"]["images"] >= first["after"]["images"]
    assert LocalizationDatabase.open(out).stats()["images"] == second["after"]["images"]
    assert [p.name for p in tmp_path.iterdir()] == ["keyframes"]  # nothing left beside it


@pytest.fixture(scope="module")
def database_without_model(box_database, tmp_path_factory) -> Path:
    source, _ = box_database  # indexed from the photos in its sibling folder db/
    root = tmp_path_factory.mktemp("nomodel")
    config = IndexConfig(vocab_size=200, max_size=480, max_features=800)
    return build_database([Path(source).parent / "db"], root / "index", config=config)


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["reduce-points", "{db}", "--write-db", "{out}"], "MODEL"),
        (["reduce-points", "{db}"], "MODEL"),
        (["reduce-images", "{db}", "--graph", "covisibility", "--write-db", "{out}"], "--graph"),
        (["reduce-images", "{db}", "--graph", "covisibility"], "--graph"),
    ],
)
def test_a_database_without_model_is_refused_in_command_line_words(
    database_without_model, tmp_path, capsys, argv, option
) -> None:
    # Issue 14: these errors spoke the API's words ("upload a COLMAP, Bundler or NVM model",
    # a `kind:` prefix) instead of naming `slimloc index --model`.
    out = tmp_path / "out"
    argv = [a.format(db=database_without_model, out=out) for a in argv]
    code, _, err = _run(argv, capsys)
    assert code == 2
    assert err.startswith(f"slimloc {argv[0]}: error: {option}: ")
    assert "slimloc index IMAGES_DIR --model MODEL_DIR" in err
    assert "upload" not in err and "kind" not in err
    assert not out.exists()


def test_reduce_images_on_the_covisibility_graph(box_database, tmp_path, capsys) -> None:
    source, queries = box_database
    out = tmp_path / "covisible"
    code, result, _ = _run(
        [
            "reduce-images",
            str(source),
            "--graph",
            "covisibility",
            "--threshold",
            "20",
            "--write-db",
            str(out),
        ],
        capsys,
    )
    assert code == 0
    # The definition, recomputed from the model's tracks: images sharing >= 20 points (a tf-idf
    # threshold of 20 would be refused, so the option cannot be silently ignored).
    model = LocalizationDatabase.open(source).model
    seen_by: dict[str, set[int]] = {}
    for image_id, point in zip(model.obs_image_id, model.obs_point, strict=True):
        seen_by.setdefault(model.images[int(image_id)].name, set()).add(int(point))
    names = sorted(seen_by)
    selected, removed = set(result["selected"]), set(result["removed"])
    for name in set(names) - removed:
        neighbours = {n for n in names if n != name and len(seen_by[n] & seen_by[name]) >= 20}
        assert neighbours & selected, name
    assert sorted(LocalizationDatabase.open(out).image_names) == sorted(selected)
    answer = Localizer(LocalizationDatabase.open(out)).localize(queries[0])
    assert answer["location"] is not None
    # Its preview draws the co-visibility graph at the reduction's threshold (a tf-idf graph
    # has no edge at 20 and would be refused).
    preview = render_database_preview(out, tmp_path / "preview.png", parent_dir=source)
    assert preview.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The same selection without --write-db.
    code, plain, _ = _run(
        ["reduce-images", str(source), "--graph", "covisibility", "--threshold", "20"], capsys
    )
    assert code == 0 and plain["selected"] == result["selected"]


def test_covisibility_needs_a_database(tmp_path, capsys) -> None:
    edges = tmp_path / "edges.txt"
    edges.write_text("a b\nb c\n")
    code, _, err = _run(["reduce-images", str(edges), "--graph", "covisibility"], capsys)
    assert code == 2 and "--graph" in err and len(err.strip().splitlines()) == 1
