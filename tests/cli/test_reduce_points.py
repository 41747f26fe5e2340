"""``slimloc reduce-points`` end to end on real models, and its one-line errors (exit code 2)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pycolmap
import pytest

from app.cli import main
from app.core.sfm_io import read_model, write_colmap_model

FIELDS = {
    "selected_points", "size", "points_total", "lower_bound", "optimal", "images_total",
    "images_satisfied", "images_capped", "total_slack", "objective", "method", "runtime_s",
}  # fmt: skip


@pytest.fixture(scope="module")
def lund_gt(shared_datasets: Path) -> Path:
    return shared_datasets / "lund_door" / "colmap_ground_truth"


def run_cli(args: list[str], capsys: pytest.CaptureFixture) -> tuple[int, dict | None, str]:
    code = main(args)
    captured = capsys.readouterr()
    return code, (json.loads(captured.out) if code == 0 and captured.out else None), captured.err


def coverage_ok(model_dir: Path, selected: list[int], b: int) -> bool:
    model = read_model(model_dir)
    keep = np.isin(model.point_ids[model.obs_point], selected)
    seen = {i: 0 for i in model.images}
    visible = dict(seen)
    for image_id, kept in zip(model.obs_image_id.tolist(), keep.tolist(), strict=True):
        visible[image_id] += 1
        seen[image_id] += kept
    return all(seen[i] >= min(b, visible[i]) for i in model.images)


def test_greedy_and_ilp_on_the_ground_truth_model(lund_gt: Path, capsys, tmp_path: Path) -> None:  # noqa: ANN001
    code, greedy, _ = run_cli(["reduce-points", str(lund_gt), "--min-points", "300"], capsys)
    assert code == 0 and set(greedy) >= FIELDS
    assert greedy["method"] == "greedy" and greedy["points_total"] == 11_384
    assert coverage_ok(lund_gt, greedy["selected_points"], 300)
    out = tmp_path / "reduced"
    code, ilp, _ = run_cli(
        ["reduce-points", str(lund_gt), "--min-points", "300", "--method", "ilp",
         "--write-model", str(out), "--output", str(tmp_path / "r.json")],
        capsys,
    )  # fmt: skip
    assert code == 0 and ilp is None  # JSON went to --output
    ilp = json.loads((tmp_path / "r.json").read_text())
    assert ilp["optimal"] and ilp["size"] == ilp["lower_bound"] <= greedy["size"]
    assert ilp["images_satisfied"] == ilp["images_total"] == 12 and ilp["total_slack"] == 0
    recon = pycolmap.Reconstruction(str(out))
    assert sorted(recon.points3D) == sorted(ilp["selected_points"])
    assert recon.num_reg_images() == 12


def test_soft_and_weighted_variants_report_their_slack(lund_gt: Path, capsys) -> None:  # noqa: ANN001
    code, soft, _ = run_cli(
        ["reduce-points", str(lund_gt), "--min-points", "500", "--method", "ilp",
         "--weights", "visibility", "--slack", "0.5", "--grid", "1"],
        capsys,
    )  # fmt: skip
    assert code == 0 and soft["weights"] == "visibility" and soft["slack"] == 0.5
    assert soft["grid"] == 1  # Park et al.'s Eq. (5): one slack per image, no cells
    # Recompute Eq. (5) with Eq. (3)'s weights independently from the model's tracks.
    model = read_model(lund_gt)
    track_ids = model.point_ids[model.obs_point]
    pairs = np.unique(np.column_stack([track_ids, model.obs_image_id]), axis=0)
    ids, q = np.unique(pairs[:, 0], return_counts=True)  # images seeing each point
    cost = dict(zip(ids.tolist(), (q.max() - q).tolist(), strict=True))
    kept = np.isin(track_ids, soft["selected_points"])
    shortfall = 0
    for image_id in model.images:
        mine = model.obs_image_id == image_id
        shortfall += max(min(500, int(mine.sum())) - int(kept[mine].sum()), 0)
    assert soft["total_slack"] == shortfall
    expected = sum(cost[i] for i in soft["selected_points"]) + 0.5 * shortfall
    assert soft["objective"] == pytest.approx(expected)
    assert soft["lower_bound"] <= soft["objective"]


def test_the_default_grid_spreads_the_kept_points_over_each_image(
    lund_gt: Path,
    capsys,  # noqa: ANN001
) -> None:
    """By default each image's 3 x 3 cells also keep ceil(B / 9) of their points, checked from
    the model's observations; --grid 1 is Park et al.'s problem, which leaves cells empty."""
    model = read_model(lund_gt)
    track_ids = model.point_ids[model.obs_point]
    camera = model.cameras[next(iter(model.images.values())).camera_id]
    for grid, expect_full_cells in ((None, True), (1, False)):
        args = ["reduce-points", str(lund_gt), "--min-points", "45"]
        code, result, _ = run_cli(args + ([] if grid is None else ["--grid", str(grid)]), capsys)
        assert code == 0 and result["grid"] == (3 if grid is None else 1)
        kept = np.isin(track_ids, result["selected_points"])
        short_cells = 0
        for image_id in model.images:
            mine = model.obs_image_id == image_id
            assert kept[mine].sum() >= min(45, mine.sum())
            xy = model.obs_xy[mine]
            cell = np.minimum((xy / [camera.width, camera.height] * 3).astype(int), 2)
            index = cell[:, 1] * 3 + cell[:, 0]
            for c in range(9):
                here = index == c
                short_cells += kept[mine][here].sum() < min(5, here.sum())
        assert (short_cells == 0) == expect_full_cells, short_cells


def test_keep_images_reduces_the_submodel(lund_gt: Path, capsys, tmp_path: Path) -> None:  # noqa: ANN001
    names = sorted(read_model(lund_gt).image_names())[:5]
    listing = tmp_path / "keyframes.json"
    listing.write_text(json.dumps({"selected": names}))
    code, result, _ = run_cli(
        ["reduce-points", str(lund_gt), "--keep-images", str(listing), "--min-points", "50"],
        capsys,
    )
    assert code == 0 and result["images_total"] == 5 and result["images_kept"] == 5
    assert result["points_total"] < 11_384


def test_console_script_prints_only_json(lund_gt: Path, tmp_path: Path) -> None:
    script = Path(sys.executable).parent / "slimloc"
    done = subprocess.run(
        [str(script), "reduce-points", str(lund_gt), "--method", "ilp", "--min-points", "30"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["optimal"] is True


@pytest.fixture(scope="module")
def truncated_model(lund_gt: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("truncated") / "model"
    write_colmap_model(read_model(lund_gt), folder)
    data = (folder / "points3D.bin").read_bytes()
    (folder / "points3D.bin").write_bytes(data[: len(data) - 1000])
    return folder


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--min-points", "0"], "--min-points: must be >= 1"),
        (["--slack", "-1"], "--slack: LAMBDA must be >= 0"),
        (["--method", "ilp", "--cooccurrence", "1", "--max-cooccurrence-terms", "1000"],
         "auxiliary variables"),
    ],
)  # fmt: skip
def test_bad_options_exit_2_with_one_line(lund_gt: Path, capsys, extra, message) -> None:  # noqa: ANN001
    code, _, err = run_cli(["reduce-points", str(lund_gt), *extra], capsys)
    assert code == 2 and message in err and err.count("\n") == 1


def test_bad_models_exit_2_with_one_line(tmp_path: Path, truncated_model: Path, capsys) -> None:  # noqa: ANN001
    (tmp_path / "empty").mkdir()
    code, _, err = run_cli(["reduce-points", str(tmp_path / "empty")], capsys)
    assert code == 2 and "is not an SfM model" in err and err.count("\n") == 1
    code, _, err = run_cli(["reduce-points", str(truncated_model)], capsys)
    assert code == 2 and "points3D.bin: truncated" in err and err.count("\n") == 1
    out = tmp_path / "never"
    code, _, _ = run_cli(["reduce-points", str(truncated_model), "--write-model", str(out)], capsys)
    assert code == 2 and not out.exists()
    shutil.rmtree(tmp_path / "empty")
