"""Real index and reduction jobs through the embedded worker processes.

A synthetic scene with a known SfM model (tests/synthetic_scenes.py) and four real photos of
the Lund door at small size are indexed by "index" jobs; reductions of every kind are then
queued together into one database name. Each published version is checked against what it
claims, independently of the cores: the kept images dominate the similarity graph (and are
connected), every image still sees min(b, visible) kept points, the statistics match the files.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from PIL import Image
from scipy.sparse.csgraph import connected_components
from sqlalchemy import select

from app import jobs
from app.config import Settings
from app.db import get_engine, migrate, session_factory
from app.models import Dataset, Job, Version, utcnow
from app.store import ArtifactStore, content_checksum
from tests.backends import FAST
from workers.queue import start_embedded_workers

INDEX_CONFIG = {"vocab_size": 150, "max_size": 400, "max_features": 800}
MIN_POINTS = 30


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    """An SQLite service with two embedded worker processes, for the whole module."""
    root = tmp_path_factory.mktemp("core-jobs")
    settings = Settings(data_dir=root, workers=2, **FAST)
    migrate(settings.database_url)
    pool = start_embedded_workers(settings)
    try:
        yield settings, session_factory(get_engine(settings.database_url))
    finally:
        pool.stop()


def _wait(session_maker, ids: list[str], timeout: float = 240) -> list[Job]:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while True:
        with session_maker() as session:
            rows = session.scalars(select(Job).where(Job.id.in_(ids))).all()
        if all(row.finished for row in rows):
            return sorted(rows, key=lambda row: ids.index(row.id))
        assert time.monotonic() < deadline, [(r.kind, r.status, r.stage) for r in rows]
        time.sleep(0.2)


def _index(settings: Settings, session_maker, folder: Path, params: dict) -> Dataset:  # type: ignore[no-untyped-def]
    """Add a dataset whose files are in ``folder`` and run its index job to the end."""
    store = ArtifactStore(settings.artifacts_dir)
    with session_maker() as session:
        dataset = Dataset(
            name=folder.name, status="queued", storage_path=str(folder), created_at=utcnow()
        )
        session.add(dataset)
        session.flush()
        job = jobs.create_job(
            session=session,
            kind="index",
            params=params,
            dataset_id=dataset.id,
            settings=settings,
        )
        dataset.index_job_id = job.id
        session.commit()
    [row] = _wait(session_maker, [job.id])
    assert row.status == "succeeded", row.error
    with session_maker() as session:
        dataset = session.get(Dataset, dataset.id)
    assert dataset.status == "succeeded"
    assert Path(dataset.database_path).parent == store.dataset_dir(dataset.id)
    return dataset


@pytest.fixture(scope="module")
def synthetic_dataset(service, tmp_path_factory: pytest.TempPathFactory) -> Dataset:  # type: ignore[no-untyped-def]
    from app.core.sfm_io import write_colmap_model
    from tests.synthetic_scenes import box_scene, orbit_views, scene_model, write_views

    settings, session_maker = service
    folder = ArtifactStore(settings.artifacts_dir).root / "uploads" / "synthetic"
    faces = box_scene(1)
    views = orbit_views(6, spread_deg=60, width=400, height=300, focal=350.0)
    paths = write_views(faces, views, folder / "place_a")
    model = scene_model(faces, views, [p.name for p in paths], max_size=400, max_features=800)
    write_colmap_model(model, folder / "model")
    params = {
        "image_dirs": ["place_a"],
        "model_path": "model",
        "locations": ["place_a"],
        "config": INDEX_CONFIG,
    }
    return _index(settings, session_maker, folder, params)


def _dominates(graph, selected: set[str]) -> bool:  # type: ignore[no-untyped-def]
    index = {name: i for i, name in enumerate(graph.ids)}
    chosen = np.zeros(len(graph.ids), dtype=bool)
    chosen[[index[name] for name in selected]] = True
    adjacency = sp.csr_matrix(graph.adjacency)
    covered = chosen | (adjacency @ chosen.astype(np.int64) > 0)
    return bool(covered.all())


def _connected_per_component(graph, selected: set[str]) -> bool:  # type: ignore[no-untyped-def]
    adjacency = sp.csr_matrix(graph.adjacency)
    _, labels = connected_components(adjacency, directed=False)
    keep = np.array([name in selected for name in graph.ids])
    sub = adjacency[keep][:, keep]
    count, sub_labels = connected_components(sub, directed=False)
    # One selected component per graph component that holds selected vertices.
    return count == len(set(labels[keep]))


def _points_seen(model, images: set[str], *, min_track: int = 1) -> dict[str, int]:  # type: ignore[no-untyped-def]
    """Per image of ``images``: how many points with >= ``min_track`` observations among
    ``images`` it observes."""
    names = {image_id: image.name for image_id, image in model.images.items()}
    obs_names = np.array([names[int(i)] for i in np.asarray(model.obs_image_id)])
    inside = np.isin(obs_names, sorted(images))
    points = np.asarray(model.obs_point)[inside]
    track = np.bincount(points, minlength=len(model.point_ids))
    counted = track[points] >= min_track
    seen: dict[str, int] = {}
    for name in obs_names[inside][counted]:
        seen[name] = seen.get(name, 0) + 1
    return seen


def test_reductions_of_every_kind_publish_checked_versions(service, synthetic_dataset) -> None:  # type: ignore[no-untyped-def]
    from app.core.database import LocalizationDatabase

    settings, session_maker = service
    specs = [
        ("keyframes", "greedy", {"cover_number": 1, "connect": True}),
        ("keyframes", "ilp", {"cover_number": 1, "connect": False, "time_limit": 10}),
        ("points", "greedy", {"min_points": MIN_POINTS}),
        ("points", "ilp", {"min_points": MIN_POINTS, "time_limit": 10}),
        ("both", "greedy", {"min_points": MIN_POINTS}),
    ]
    with session_maker() as session:
        ids = [
            jobs.create_job(
                session=session,
                kind="reduction",
                params={"database": "synthetic", "kind": kind, "method": method, "params": p},
                dataset_id=synthetic_dataset.id,
                settings=settings,
            ).id
            for kind, method, p in specs
        ]
        session.commit()
    rows = _wait(session_maker, ids)
    assert [row.status for row in rows] == ["succeeded"] * len(specs), [r.error for r in rows]
    assert sorted(row.result["version"] for row in rows) == list(range(1, len(specs) + 1))

    source = LocalizationDatabase.open(Path(synthetic_dataset.database_path))
    source_model = source.model
    full_graph = source.similarity_graph()
    store = ArtifactStore(settings.artifacts_dir)
    with session_maker() as session:
        versions = {
            v.job_id: v for v in session.scalars(select(Version).where(Version.name == "synthetic"))
        }
    for row, (kind, method, params) in zip(rows, specs, strict=True):
        version = versions[row.id]
        path = store.version_path("synthetic", version.version)
        assert content_checksum(path) == (version.checksum, version.size_bytes)
        reduced = LocalizationDatabase.open(path)
        stats = version.statistics
        assert (stats["kind"], stats["method"]) == (kind, method)
        assert stats["before"]["images"] == len(source.image_names)
        assert stats["after"]["images"] == len(reduced.image_names)
        assert stats["after"]["points"] == (reduced.model.num_points if reduced.model else 0)
        kept_images = set(reduced.image_names)
        if kind in ("keyframes", "both"):
            # The keyframes dominate the graph the job covered (the default threshold when none
            # is given), and the images no keyframe can cover stay as their own (issue 11).
            covered, _ = source.keyframe_graph(
                graph=params.get("graph", "tfidf"), threshold=params.get("threshold")
            )
            selected = set(stats["keyframes"]["selected"])
            assert kept_images == selected | set(stats["keyframes"]["removed"])
            assert _dominates(covered, kept_images) and _dominates(full_graph, kept_images)
            if params.get("connect", True):
                assert _connected_per_component(covered, selected)
        else:
            assert kept_images == set(source.image_names)
        if kind in ("points", "both"):
            kept_points = {int(i) for i in reduced.model.point_ids}
            assert 0 < len(kept_points) < source_model.num_points
            # What each kept image saw before this step: all its points, or (after keyframes)
            # the points of the submodel, those seen twice among the keyframes (Sec. 3.4).
            before = _points_seen(source_model, kept_images, min_track=1 if kind == "points" else 2)
            after = _points_seen(reduced.model, kept_images)
            for name in kept_images:
                assert after.get(name, 0) >= min(MIN_POINTS, before.get(name, 0)), (kind, name)
            summary = stats["points"]
            assert summary["size"] == len(kept_points)
            if method == "ilp":
                assert summary["lower_bound"] <= summary["objective"] + 1e-6
        if method == "ilp" and kind == "keyframes":
            assert stats["keyframes"]["lower_bound"] <= stats["keyframes"]["size"]


def test_real_photos_index_and_keyframes(service, shared_datasets: Path) -> None:  # type: ignore[no-untyped-def]
    from app.core.database import LocalizationDatabase

    settings, session_maker = service
    folder = ArtifactStore(settings.artifacts_dir).root / "uploads" / "lund"
    (folder / "lund_door").mkdir(parents=True)
    images = sorted((shared_datasets / "lund_door" / "images").glob("*.JPG"))[:4]
    for source in images:
        with Image.open(source) as image:
            image.thumbnail((400, 400))
            image.save(folder / "lund_door" / source.name, quality=90)
    dataset = _index(
        settings,
        session_maker,
        folder,
        {
            "image_dirs": ["lund_door"],
            "model_path": None,
            "locations": None,
            "config": {"vocab_size": 200, "max_size": 400, "max_features": 800},
        },
    )
    assert dataset.images == 4 and dataset.points == 0
    assert LocalizationDatabase.open(Path(dataset.database_path)).image_names == [
        p.name for p in images
    ]
    with session_maker() as session:
        keyframes = jobs.create_job(
            session=session,
            kind="reduction",
            params={"database": "lund", "kind": "keyframes", "method": "greedy", "params": {}},
            dataset_id=dataset.id,
            settings=settings,
        )
        points = jobs.create_job(
            session=session,
            kind="reduction",
            params={"database": "lund", "kind": "points", "method": "greedy", "params": {}},
            dataset_id=dataset.id,
            settings=settings,
        )
        session.commit()
    done, failed = _wait(session_maker, [keyframes.id, points.id])
    assert done.status == "succeeded", done.error
    assert done.result["version"] == 1
    assert 1 <= done.result["statistics"]["after"]["images"] <= 4
    # No model: a points reduction fails naming the field, and publishes nothing.
    assert failed.status == "failed"
    assert failed.error["field"] == "kind" and "SfM model" in failed.error["message"]
    with session_maker() as session:
        assert [
            v.version for v in session.scalars(select(Version).where(Version.name == "lund"))
        ] == [1]
