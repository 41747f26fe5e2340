"""``slimloc evaluate`` on real photos: training photos are recognized, pose errors against a real
ground truth are small and against a deliberately wrong one large, bad input exits 2."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from pathlib import Path

import pytest

from app.cli import main
from app.core.database import IndexConfig, build_database, is_database_dir

# Small on purpose: the measures, not the index, are under test here.
CONFIG = IndexConfig(vocab_size=512, max_features=1024, max_size=640)
LUND = ["DSC_0001.JPG", "DSC_0004.JPG", "DSC_0007.JPG"]
SACRE = ["02928139_3448003521.jpg", "10265353_3838484249.jpg", "32809961_8274055477.jpg"]


def _link_folder(root: Path, shared: Path, place: str, names: list[str]) -> Path:
    folder = root / place
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        target = folder / name
        if not target.exists():
            target.symlink_to(shared / place / "images" / name)
    return folder


def _cached_database(test_cache: Path, key_source: dict, build) -> Path:
    key = hashlib.sha256(json.dumps(key_source, sort_keys=True).encode()).hexdigest()[:12]
    target = test_cache / "evaluation" / f"db-{key}"
    if not is_database_dir(target):
        build(target)
    return target


@pytest.fixture(scope="module")
def place_folders(shared_datasets: Path, tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("places")
    return {
        "lund_door": _link_folder(root, shared_datasets, "lund_door", LUND),
        "sacre_coeur": _link_folder(root, shared_datasets, "sacre_coeur", SACRE),
    }


@pytest.fixture(scope="module")
def two_place_database(place_folders: dict[str, Path], test_cache: Path) -> Path:
    source = {
        "places": {k: sorted(p.name for p in v.iterdir()) for k, v in place_folders.items()},
        "config": repr(CONFIG),
        "kind": "two-place",
    }
    return _cached_database(
        test_cache,
        source,
        lambda out: build_database(list(place_folders.values()), out, config=CONFIG),
    )


def _run(argv: list[str], capsys) -> tuple[int, dict | None, str]:
    code = main(argv)
    captured = capsys.readouterr()
    payload = json.loads(captured.out) if code == 0 and captured.out.strip() else None
    return code, payload, captured.err


def test_training_photos_are_all_recognized_and_report_has_plots(
    two_place_database: Path, place_folders: dict[str, Path], tmp_path: Path, capsys
) -> None:
    code, result, _ = _run(
        [
            "evaluate",
            str(two_place_database),
            str(place_folders["lund_door"]),
            str(place_folders["sacre_coeur"]),
            "--report",
            str(tmp_path / "report"),
        ],
        capsys,
    )
    assert code == 0
    assert result["queries"] == 6
    assert result["correctly_localized"] == 6
    assert result["wrongly_localized"] == 0 and result["not_localized"] == 0
    assert result["stats"]["images"] == 6
    assert [q["expected_location"] for q in result["per_query"]] == ["lund_door"] * 3 + [
        "sacre_coeur"
    ] * 3
    assert result["timing_ms"]["total"]["p50"] > 0
    report = Path(result["report"])
    text = report.read_text()
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(images) >= 2
    for name in images:
        data = (report.parent / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_location_labels_override_folder_names(
    two_place_database: Path, place_folders: dict[str, Path], tmp_path: Path, capsys
) -> None:
    output = tmp_path / "out.json"
    # Label the lund photos as the other place: every one of them is now "wrongly localized".
    code = main(
        [
            "evaluate",
            str(two_place_database),
            str(place_folders["lund_door"]),
            "--location",
            "sacre_coeur",
            "--output",
            str(output),
        ]
    )
    assert code == 0
    result = json.loads(output.read_text())
    assert result["wrongly_localized"] == 3 and result["correctly_localized"] == 0


def test_bad_input_exits_2(
    two_place_database: Path, place_folders: dict[str, Path], tmp_path: Path, capsys
) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.txt").write_text("not a photo")
    code, _, err = _run(["evaluate", str(two_place_database), str(empty)], capsys)
    assert code == 2 and "no images" in err

    code, _, err = _run(["evaluate", str(tmp_path), str(place_folders["lund_door"])], capsys)
    assert code == 2 and "not a slimloc database" in err

    code, _, err = _run(
        [
            "evaluate",
            str(two_place_database),
            str(place_folders["lund_door"]),
            "--location",
            "a",
            "--location",
            "b",
        ],
        capsys,
    )
    assert code == 2 and "--location" in err

    truncated = tmp_path / "truncated"
    truncated.mkdir()
    data = (place_folders["lund_door"] / LUND[0]).read_bytes()
    (truncated / "cut.jpg").write_bytes(data[: len(data) // 3])
    code, _, err = _run(["evaluate", str(two_place_database), str(truncated)], capsys)
    assert code == 2 and "cut.jpg" in err
    assert not (tmp_path / "report").exists()


# ---------------------------------------------------------------------------- pose accuracy

LUND_QUERIES = ["DSC_0003.JPG", "DSC_0006.JPG", "DSC_0009.JPG"]


@pytest.fixture(scope="module")
def lund_pose_database(shared_datasets: Path, test_cache: Path, tmp_path_factory) -> Path:
    """lund_door indexed with its pycolmap model, minus the query photos (Havlena Sec. 3.4)."""
    from tests.sfm_cache import colmap_model

    model_dir = colmap_model(shared_datasets, test_cache, "lund_door")
    source = {
        "model": model_dir.name,
        "config": repr(CONFIG),
        "queries": LUND_QUERIES,
        "kind": "lund-pose",
    }

    def build(out: Path) -> None:
        from app.core.database import LocalizationDatabase

        full = tmp_path_factory.mktemp("lund_full") / "db"
        build_database(
            [shared_datasets / "lund_door" / "images"], full, model_path=model_dir, config=CONFIG
        )
        database = LocalizationDatabase.open(full)
        keep = [n for n in database.image_names if n not in LUND_QUERIES]
        database.write_subset(out, keep_images=keep)
        shutil.rmtree(full)

    return _cached_database(test_cache, source, build)


@pytest.fixture(scope="module")
def lund_queries(shared_datasets: Path, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("lund_queries")
    return _link_folder(root, shared_datasets, "lund_door", LUND_QUERIES)


def _write_shuffled_ground_truth(source: Path, target: Path) -> None:
    """The ground truth with the query images' names rotated among themselves: every query is
    then compared with another camera's pose, while the database images still align."""
    target.mkdir()
    for name in ("cameras.txt", "points3D.txt"):
        shutil.copy(source / name, target / name)
    lines = (source / "images.txt").read_text().splitlines()
    rotate = {LUND_QUERIES[i]: LUND_QUERIES[(i + 1) % 3] for i in range(3)}
    out = []
    for line in lines:
        parts = line.split()
        if line.startswith("#") or len(parts) != 10 or not parts[0].isdigit():
            out.append(line)
            continue
        parts[9] = rotate.get(parts[9], parts[9])
        out.append(" ".join(parts))
    (target / "images.txt").write_text("\n".join(out) + "\n")


def test_pose_errors_small_against_ground_truth_and_large_against_a_wrong_one(
    lund_pose_database: Path, lund_queries: Path, shared_datasets: Path, tmp_path: Path, capsys
) -> None:
    truth = shared_datasets / "lund_door" / "colmap_ground_truth"
    code, right, _ = _run(
        ["evaluate", str(lund_pose_database), str(lund_queries), "--ground-truth", str(truth)],
        capsys,
    )
    assert code == 0
    assert right["registered"] == 3 and right["with_ground_truth"] == 3
    assert right["alignment"]["images"] == 9
    # Neighbouring ground-truth cameras are ~1.3 units apart; a localized query lands within a
    # few percent of that (the pose refines the EXIF focal length, 2312 px, towards the
    # calibrated 2435 px; with the EXIF value alone centres were ~0.9 units off in depth).
    assert right["position_error"]["q3"] < 0.25
    assert right["rotation_error_deg"]["q3"] < 1.0

    wrong_truth = tmp_path / "wrong"
    _write_shuffled_ground_truth(truth, wrong_truth)
    code, wrong, _ = _run(
        [
            "evaluate",
            str(lund_pose_database),
            str(lund_queries),
            "--ground-truth",
            str(wrong_truth),
        ],
        capsys,
    )
    assert code == 0
    # Each query is now compared with a camera three or more positions along the arc.
    assert wrong["position_error"]["q1"] > 3.0
    assert wrong["position_error"]["q1"] > 3 * right["position_error"]["q3"]
    assert wrong["rotation_error_deg"]["median"] > 5.0


def test_ground_truth_with_other_names_exits_2(
    lund_pose_database: Path, lund_queries: Path, shared_datasets: Path, tmp_path: Path, capsys
) -> None:
    code, _, err = _run(
        [
            "evaluate",
            str(lund_pose_database),
            str(lund_queries),
            "--ground-truth",
            str(shared_datasets / "sacre_coeur"),
        ],
        capsys,
    )
    assert code == 2
    renamed = tmp_path / "renamed"
    renamed.mkdir()
    truth = shared_datasets / "lund_door" / "colmap_ground_truth"
    for name in ("cameras.txt", "points3D.txt"):
        shutil.copy(truth / name, renamed / name)
    text = (truth / "images.txt").read_text().replace("DSC_", "IMG_")
    (renamed / "images.txt").write_text(text)
    code, _, err = _run(
        ["evaluate", str(lund_pose_database), str(lund_queries), "--ground-truth", str(renamed)],
        capsys,
    )
    assert code == 2 and "ground" in err.lower() and "names" in err


def test_database_preview_of_a_reduction(lund_pose_database: Path, tmp_path: Path) -> None:
    """The PNG served at GET /databases/{name}/versions/{v}/preview.png."""
    import numpy as np
    from PIL import Image

    from app.core.database import LocalizationDatabase
    from app.core.plots import render_database_preview

    source = LocalizationDatabase.open(lund_pose_database)
    reduced = source.write_subset(tmp_path / "reduced", keep_images=source.image_names[::3])
    out = render_database_preview(reduced, tmp_path / "preview.png", parent_dir=lund_pose_database)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with Image.open(out) as image:
        pixels = np.asarray(image.convert("RGB")).astype(int)
    assert pixels.shape[1] > pixels.shape[0]  # two panels: graph and point cloud
    red = (pixels[..., 0] > 180) & (pixels[..., 1] < 80) & (pixels[..., 2] < 80)
    blue = (pixels[..., 2] > 150) & (pixels[..., 0] < 80)
    assert red.sum() > 50 and blue.sum() > 50  # keyframes and kept points are drawn
    alone = render_database_preview(lund_pose_database, tmp_path / "alone.png")
    assert alone.stat().st_size > 5000


def test_compare_reports_each_database(
    two_place_database: Path, place_folders: dict[str, Path], tmp_path: Path, capsys
) -> None:
    from app.core.database import LocalizationDatabase

    source = LocalizationDatabase.open(two_place_database)
    keep = [n for n in source.image_names if n.endswith((LUND[0], SACRE[0]))]
    reduced = source.write_subset(tmp_path / "two_keyframes", keep_images=keep)
    code, result, err = _run(
        [
            "evaluate",
            str(two_place_database),
            str(place_folders["lund_door"]),
            str(place_folders["sacre_coeur"]),
            "--compare",
            str(reduced),
            "--report",
            str(tmp_path / "report"),
        ],
        capsys,
    )
    assert code == 0
    (compared,) = result["compared"]
    assert compared["stats"]["images"] == 2
    # Each kept photo recognizes itself; the others may or may not find their keyframe.
    assert compared["correctly_localized"] >= 2
    assert compared["queries"] == result["queries"] == 6
    assert err.count("of 6 queries") == 2
    text = (tmp_path / "report" / "report.md").read_text()
    assert "preview_two_keyframes.png" in text and "| two_keyframes | 2 |" in text


def test_a_reduction_of_a_reduction_is_aligned_through_its_first_source(
    lund_pose_database: Path, lund_queries: Path, shared_datasets: Path, tmp_path: Path, capsys
) -> None:
    # Issue 14: the README's `evaluate --ground-truth` on keyframes -> points (2 images) failed
    # with "only 2 of the database model's 2 images appear in the ground truth": the frame was
    # taken from the 2-image parent instead of the database that parent was reduced from.
    from app.core.database import LocalizationDatabase

    source = LocalizationDatabase.open(lund_pose_database)
    keyframes = source.write_subset(tmp_path / "keyframes", keep_images=source.image_names[:2])
    keyframes_db = LocalizationDatabase.open(keyframes)
    points = keyframes_db.model.point_ids[::2].tolist()
    small = keyframes_db.write_subset(tmp_path / "small", keep_point_ids=points)
    truth = shared_datasets / "lund_door" / "colmap_ground_truth"
    argv = ["evaluate", str(small), str(lund_queries), "--ground-truth", str(truth)]
    code, result, err = _run(argv, capsys)
    assert code == 0, err
    assert result["alignment"]["images"] == 9  # the frame of the 9-image source database

    shutil.rmtree(keyframes)  # the chain is broken: only the 2-image model is left
    code, _, err = _run(argv, capsys)
    assert code == 2
    assert "has only 2 registered image(s), all in the ground truth" in err
    assert "only 2 of the database model's 2" not in err
