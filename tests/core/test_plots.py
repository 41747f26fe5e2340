"""Plots and reports: real PNGs (header, size, not blank), layouts that separate what they should,
and reports that reference every plot they write."""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from PIL import Image

from app.core import plots
from app.core.report import EvaluatedDatabase, markdown_table, write_evaluation_report

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def assert_valid_png(path: Path, *, min_colours: int = 3) -> None:
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    with Image.open(path) as image:
        image.verify()
    with Image.open(path) as image:
        pixels = np.asarray(image.convert("RGB"))
    assert pixels.shape[0] > 100 and pixels.shape[1] > 100
    # Not a blank canvas: something was drawn in several colours.
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) >= min_colours


def _two_cliques_and_a_path(n: int = 12) -> sp.csr_matrix:
    dense = np.zeros((2 * n + 5, 2 * n + 5))
    dense[:n, :n] = 1
    dense[n : 2 * n, n : 2 * n] = 1
    for i in range(2 * n, 2 * n + 4):
        dense[i, i + 1] = dense[i + 1, i] = 1
    np.fill_diagonal(dense, 0)
    return sp.csr_matrix(dense)


def test_layout_separates_components_and_is_finite() -> None:
    adjacency = _two_cliques_and_a_path()
    positions = plots.graph_layout(adjacency)
    assert positions.shape == (adjacency.shape[0], 2)
    assert np.isfinite(positions).all()
    clique_a, clique_b = positions[:12], positions[12:24]
    # Components are packed side by side: their bounding boxes do not overlap.
    overlap_x = min(clique_a[:, 0].max(), clique_b[:, 0].max()) - max(
        clique_a[:, 0].min(), clique_b[:, 0].min()
    )
    overlap_y = min(clique_a[:, 1].max(), clique_b[:, 1].max()) - max(
        clique_a[:, 1].min(), clique_b[:, 1].min()
    )
    assert overlap_x < 0 or overlap_y < 0


def test_layout_of_a_large_sparse_graph_is_fast() -> None:
    rng = np.random.default_rng(0)
    n = 3000
    rows = np.arange(n - 1)
    chain = sp.coo_matrix((np.ones(n - 1), (rows, rows + 1)), shape=(n, n))
    extra = sp.random(n, n, density=3 / n, random_state=rng, format="coo")
    adjacency = sp.csr_matrix(chain + extra)
    adjacency = ((adjacency + adjacency.T) > 0).astype(float)
    adjacency.setdiag(0)
    adjacency.eliminate_zeros()
    started = time.perf_counter()
    positions = plots.graph_layout(adjacency)
    assert time.perf_counter() - started < 20
    assert np.isfinite(positions).all()


def test_similarity_graph_png_marks_keyframes(tmp_path: Path) -> None:
    adjacency = _two_cliques_and_a_path()
    out = plots.plot_similarity_graph(
        adjacency, tmp_path / "graph.png", keyframes=np.array([0, 12])
    )
    assert_valid_png(out)
    with Image.open(out) as image:
        pixels = np.asarray(image.convert("RGB")).astype(int)
    red = (pixels[..., 0] > 180) & (pixels[..., 1] < 80) & (pixels[..., 2] < 80)
    assert red.sum() > 20  # the keyframe markers are drawn
    # Only a finished file is visible in the folder.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["graph.png"]


def test_top_view_uses_camera_up(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    # A facade in the x-z plane with y as the up direction: from above it is a line along x.
    xyz = np.column_stack([rng.uniform(-5, 5, 2000), rng.uniform(0, 10, 2000), np.zeros(2000)])
    basis = plots.top_view_basis(np.array([0.0, 1.0, 0.0]), xyz)
    flat = xyz @ basis.T
    spread = np.sort(flat.std(axis=0))
    assert spread[0] < 1e-9 and spread[1] > 2
    kept = np.zeros(2000, dtype=bool)
    kept[::4] = True
    out = plots.plot_point_cloud_top_view(
        xyz,
        tmp_path / "top.png",
        kept=kept,
        camera_centres=np.array([[0.0, 1.5, -8.0]]),
        camera_up=np.array([0.0, 1.0, 0.0]),
    )
    assert_valid_png(out)


def test_registered_vs_size_and_bars(tmp_path: Path) -> None:
    out = plots.plot_registered_vs_size(
        {"greedy": [(10, 30), (20, 35)], "ilp": [(8, 29), (18, 36)]},
        tmp_path / "curve.png",
        queries=40,
        full=(50, 38),
    )
    assert_valid_png(out)
    bars = plots.plot_grouped_bars(
        ["t=0.1 CN1", "t=0.1 CN2"],
        {"greedy DS": [5, 8], "ilp DS": [4, 7]},
        tmp_path / "bars.png",
        ylabel="images",
        title="sizes",
    )
    assert_valid_png(bars)


def test_markdown_table() -> None:
    table = markdown_table(["a", "b"], [[1, None], [0.12345, "x|y"]])
    assert table.splitlines() == ["| a | b |", "|---|---|", "| 1 | – |", "| 0.123 | x\\|y |"]


def _result(registered: int, correct: int, queries: int = 4) -> dict:
    per_query = [
        {
            "image": f"q{i}.jpg",
            "expected_location": "door",
            "location": "door" if i < correct else None,
            "outcome": "correct" if i < correct else "none",
            "pose_inliers": 40 if i < registered else 0,
            "position_error": 0.01 * i if i < registered else None,
            "rotation_error_deg": 0.1 if i < registered else None,
            "timing_ms": {"total": 100.0 + i},
        }
        for i in range(queries)
    ]
    return {
        "queries": queries,
        "correctly_localized": correct,
        "wrongly_localized": 0,
        "not_localized": queries - correct,
        "registered": registered,
        "position_error": {"q1": 0.01, "median": 0.02, "q3": 0.03},
        "rotation_error_deg": {"q1": 0.1, "median": 0.1, "q3": 0.1},
        "timing_ms": {"total": {"p50": 101.0, "p90": 103.0}},
        "per_query": per_query,
    }


def test_report_contains_its_plots(tmp_path: Path) -> None:
    runs = [
        EvaluatedDatabase("full", _result(4, 4), {"images": 12, "points": 1000, "bytes": 123456}),
        EvaluatedDatabase("greedy", _result(3, 4), {"images": 6, "points": 500, "bytes": 60000}),
    ]
    report = write_evaluation_report(tmp_path / "report", runs)
    text = report.read_text()
    referenced = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert referenced, "the report embeds no image"
    for name in referenced:
        assert_valid_png(report.parent / name)
    assert "| full | 12 | 1000 |" in text
    assert "q3.jpg" in text


def test_layout_packs_each_group_into_its_own_block() -> None:
    # Place "a": the first clique and the path (not contiguous by index); "b": the other clique.
    adjacency = _two_cliques_and_a_path()
    n = adjacency.shape[0]
    groups = ["b" if 12 <= i < 24 else "a" for i in range(n)]
    positions = plots.graph_layout(adjacency, groups=groups)
    names = np.array(groups)
    boxes = {
        g: (positions[names == g].min(axis=0), positions[names == g].max(axis=0)) for g in "ab"
    }
    (low_a, high_a), (low_b, high_b) = boxes["a"], boxes["b"]
    overlap = np.minimum(high_a, high_b) - np.maximum(low_a, low_b)
    assert (overlap < 0).any()  # the blocks' bounding boxes are disjoint
    anchors = plots.group_label_anchors(positions, groups)
    assert anchors["b"] == (low_b[0], high_b[1])  # top-left corner of the block


def test_graph_panel_names_every_place() -> None:
    from matplotlib.figure import Figure

    adjacency = _two_cliques_and_a_path()
    groups = ["door"] * 12 + ["basilica"] * 12 + ["basilica"] * 5
    axes = Figure().add_subplot()
    plots.draw_similarity_graph(axes, adjacency, np.array([0, 12]), groups=groups)
    labels = sorted(text.get_text() for text in axes.texts)
    assert labels == ["basilica (1 of 17 images)", "door (1 of 12 images)"]


@pytest.fixture(scope="module")
def box_reduction(tmp_path_factory) -> tuple[Path, Path]:
    """A one-place synthetic database with an exact model, reduced by keyframes then points."""
    from app.core.database import IndexConfig, build_database
    from app.core.reduce import reduce_database
    from app.core.sfm_io import write_colmap_model
    from tests.synthetic_scenes import box_scene, orbit_views, scene_model, write_views

    root = tmp_path_factory.mktemp("box_preview")
    faces = box_scene(1)
    views = orbit_views(8, spread_deg=70)
    paths = write_views(faces, views, root / "box")
    write_colmap_model(scene_model(faces, views, [p.name for p in paths]), root / "model")
    source = build_database(
        [root / "box"],
        root / "index",
        model_path=root / "model",
        config=IndexConfig(vocab_size=500, max_size=640, max_features=1500),
    )
    reduced = root / "both"
    reduce_database(
        source, reduced, kind="both", method="greedy", params={"min_points": 30, "threshold": 0.3}
    )
    return source, reduced


def test_preview_counts_points_of_the_keyframes_submodel(box_reduction, tmp_path: Path) -> None:
    """Regression: "100 of 14907 points" counted the kept points against the whole dataset
    although the point step only ever saw the points of the keyframes' submodel."""
    from app.core.database import LocalizationDatabase

    source_dir, reduced_dir = box_reduction
    source, reduced = LocalizationDatabase.open(source_dir), LocalizationDatabase.open(reduced_dir)
    model = source.model
    assert len(reduced.image_names) < len(source.image_names)
    # The keyframes' submodel by brute force: points with >= 2 observations in kept images.
    kept_images = set(reduced.image_names)
    seen_by = {}
    for image_id, point in zip(model.obs_image_id, model.obs_point, strict=True):
        if model.images[int(image_id)].name in kept_images:
            seen_by[int(point)] = seen_by.get(int(point), 0) + 1
    seen = sum(1 for count in seen_by.values() if count >= 2)
    kept, total = reduced.model.num_points, model.num_points
    assert kept < seen < total

    figure = plots.database_preview_figure(reduced_dir, parent_dir=source_dir)
    graph_axes, top_axes = figure.axes
    assert [text.get_text() for text in graph_axes.texts] == [
        f"box ({len(kept_images)} of {len(source.image_names)} images)"
    ]
    title = top_axes.get_title()
    assert f"{kept} points kept of the {seen} the keyframes see ({total} in all)" in title
    assert "units" in top_axes.get_xlabel() and "units" in top_axes.get_ylabel()
    legend = [text.get_text() for text in top_axes.get_legend().get_texts()]
    assert f"kept points ({kept})" in legend
    assert f"removed by the point reduction ({seen - kept})" in legend
    assert f"not seen by the keyframes ({total - seen})" in legend

    # Tight layout: no white band wider than a few rows above or below the drawing.
    out = plots.render_database_preview(reduced_dir, tmp_path / "p.png", parent_dir=source_dir)
    assert_valid_png(out)
    with Image.open(out) as image:
        pixels = np.asarray(image.convert("L"))
    inked_rows = np.flatnonzero((pixels < 250).any(axis=1))
    inked_cols = np.flatnonzero((pixels < 250).any(axis=0))
    assert inked_rows[0] <= 20 and pixels.shape[0] - inked_rows[-1] <= 20
    assert inked_cols[0] <= 20 and pixels.shape[1] - inked_cols[-1] <= 20


def test_place_top_view_needs_points_and_a_known_place(box_reduction, tmp_path: Path) -> None:
    from app.core.database import IndexConfig, LocalizationDatabase, build_database
    from app.core.errors import InputError

    source_dir, _ = box_reduction
    source = LocalizationDatabase.open(source_dir)
    view = plots.place_top_view(source)
    assert view["place"] == "box" and view["points_total"] == source.model.num_points
    with pytest.raises(InputError) as unknown:
        plots.place_top_view(source, "elsewhere")
    assert unknown.value.field == "place" and "box" in unknown.value.message
    # The same photos without a model: no points, so no top view (the API's 422).
    photos = source_dir.parent / "box"
    bare = build_database(
        [photos], tmp_path / "bare", config=IndexConfig(vocab_size=64, max_size=320)
    )
    with pytest.raises(InputError) as no_points:
        plots.place_top_view(LocalizationDatabase.open(bare))
    assert no_points.value.field == "version"
