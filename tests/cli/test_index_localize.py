"""``slimloc index`` and ``slimloc localize``: outputs and the one-line errors (exit code 2)."""

from __future__ import annotations

import json
import shutil

import pytest

from app.cli import main
from app.core.sfm_io import write_colmap_model
from tests.synthetic_scenes import box_scene, orbit_views, scene_model, write_views

SMALL = ["--vocab-size", "300", "--max-size", "480", "--max-features", "1200"]


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    faces = box_scene(1)
    views = orbit_views(6, spread_deg=50, width=480, height=360, focal=420.0)
    paths = write_views(faces, views, root / "place_a")
    write_views(
        box_scene(2),
        orbit_views(4, width=480, height=360, focal=420.0),
        root / "place_b",
        prefix="other",
    )
    queries = write_views(
        faces,
        orbit_views(2, spread_deg=30, offset=2.0, width=480, height=360, focal=420.0),
        root / "queries",
        prefix="q",
    )
    model = scene_model(faces, views, [p.name for p in paths], max_size=480, max_features=1200)
    write_colmap_model(model, root / "model")
    return {"root": root, "queries": queries, "model": root / "model"}


def _run(argv, capsys):
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def database(scene, tmp_path_factory):
    out = tmp_path_factory.mktemp("db") / "index"
    code = main(
        [
            str(a)
            for a in [
                "index",
                scene["root"] / "place_a",
                scene["root"] / "place_b",
                "--output",
                out,
                "--model",
                scene["model"],
                *SMALL,
            ]
        ]
    )
    assert code == 0
    return out


def test_index_prints_a_summary(database, capsys, scene, tmp_path):
    out = tmp_path / "again"
    code, stdout, _ = _run(
        [
            "index",
            scene["root"] / "place_b",
            "--output",
            out,
            "--location",
            "B",
            "--vocabulary",
            database,
            *SMALL,
        ],
        capsys,
    )
    assert code == 0
    summary = json.loads(stdout)
    assert summary["images"] == 4 and summary["places"] == ["B"] and summary["points"] == 0
    assert (out / "graph.npz").is_file()


def test_localize_prints_the_issue_fields(database, scene, capsys, tmp_path):
    code, stdout, stderr = _run(["localize", database, *scene["queries"]], capsys)
    assert code == 0, stderr
    results = json.loads(stdout)
    assert [r["image"] for r in results] == [str(p) for p in scene["queries"]]
    for result in results:
        assert set(result) == {"image", "location", "match", "pose", "reason", "timing_ms"}
        assert result["location"] == "place_a"
        assert result["reason"] is None
        assert set(result["match"]) == {"image", "score", "inliers", "inlier_ratio", "runner_up"}
        assert {"qvec", "tvec", "center", "inliers"} <= set(result["pose"])
        assert len(result["pose"]["qvec"]) == 4 and len(result["pose"]["tvec"]) == 3
        assert set(result["timing_ms"]) == {
            "features",
            "retrieval",
            "verification",
            "pose",
            "total",
        }
    code, stdout, stderr = _run(
        ["localize", database, scene["queries"][0], "--verification", "paper"], capsys
    )
    assert code == 0, stderr
    # A planar synthetic scene: the paper's homography rule accepts it too.
    paper = json.loads(stdout)[0]
    assert paper["location"] == "place_a" and paper["match"]["inliers"] >= 100
    target = tmp_path / "out" / "result.json"
    code, stdout, _ = _run(["localize", database, scene["queries"][0], "--output", target], capsys)
    assert code == 0 and stdout == ""
    assert json.loads(target.read_text())[0]["location"] == "place_a"


def test_unknown_verification_preset_is_exit_2(database, scene, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["localize", str(database), str(scene["queries"][0]), "--verification", "homography"])
    stderr = capsys.readouterr().err
    assert exit_.value.code == 2 and "--verification" in stderr and "paper" in stderr


def _error(argv, capsys) -> str:
    code, stdout, stderr = _run(argv, capsys)
    assert code == 2, (stdout, stderr)
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    return lines[0]


def test_truncated_image_is_named(scene, capsys, tmp_path):
    folder = tmp_path / "photos"
    shutil.copytree(scene["root"] / "place_b", folder)
    jpeg = folder / "broken.jpg"
    data = (scene["root"] / "queries" / "q_00.png").read_bytes()
    jpeg.write_bytes(data[: len(data) // 3])
    line = _error(["index", folder, "--output", tmp_path / "db", *SMALL], capsys)
    assert "broken.jpg" in line and "truncated" in line
    assert not (tmp_path / "db").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # nothing half-written


def test_folder_without_images(capsys, tmp_path):
    (tmp_path / "empty").mkdir()
    line = _error(["index", tmp_path / "empty", "--output", tmp_path / "db"], capsys)
    assert "no images in" in line


def test_image_over_the_pixel_limit(scene, capsys, tmp_path):
    line = _error(
        [
            "index",
            scene["root"] / "place_b",
            "--output",
            tmp_path / "db",
            "--max-pixels",
            "1000",
            *SMALL,
        ],
        capsys,
    )
    assert "over the limit of 1000 pixels" in line and "other_00.png" in line


def test_model_images_not_matching_the_folder(scene, capsys, tmp_path):
    line = _error(
        [
            "index",
            scene["root"] / "place_b",
            "--output",
            tmp_path / "db",
            "--model",
            scene["model"],
            *SMALL,
        ],
        capsys,
    )
    assert "not in the image folder" in line


def test_query_database_with_another_vocabulary(database, scene, capsys, tmp_path):
    other = tmp_path / "other"
    assert (
        main(
            [
                "index",
                str(scene["root"] / "place_b"),
                "--output",
                str(other),
                "--vocab-size",
                "100",
                "--max-size",
                "480",
            ]
        )
        == 0
    )
    capsys.readouterr()
    line = _error(["localize", database, other], capsys)
    assert "another vocabulary" in line


def test_unreadable_query_and_non_database(database, capsys, tmp_path):
    bad = tmp_path / "query.jpg"
    bad.write_bytes(b"\xff\xd8\xff garbage")
    assert "query.jpg" in _error(["localize", database, bad], capsys)
    assert "not a slimloc database" in _error(["localize", tmp_path, bad], capsys)
