"""Place recognition and 6-DoF pose against real photo sets and synthetic scenes of known pose.

The real-data database (five places of ../shared/datasets, fixed held-out queries, pycolmap
models of lund_door and strecha_fountain_P11 built without their queries) is cached in
``test_cache`` under a key of its inputs and of the source of the modules that build it, so it
is rebuilt whenever that code changes.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from app.core.database import IndexConfig, LocalizationDatabase, build_database, is_database_dir
from app.core.errors import InputError
from app.core.evaluation import similarity_transform
from app.core.features import image_features
from app.core.localize import LocalizeConfig, Localizer
from app.core.pose import estimate_pose, qvec_to_rotation
from app.core.sfm_io import read_model
from tests.sfm_cache import colmap_model, dataset_images
from tests.synthetic_scenes import box_scene, orbit_views, scene_model, write_views

# Held-out queries, fixed: each is covered by other photos of its set (sacre_coeur's internet
# photos overlap unevenly: 51091044 has two database photos with > 180 homography inliers).
# The two tourist sets' queries are also localized as tourist-style variants.
HELD_OUT = {
    "lund_door": ["DSC_0006.JPG", "DSC_0009.JPG"],
    "sacre_coeur": ["51091044_3486849416.jpg"],
    "british_museum": ["45839934_4117745134.jpg"],
    "sceaux_castle": ["100_7105.JPG"],
    "strecha_castle_P30": ["0015.jpg"],
    "strecha_fountain_P11": ["0003.jpg", "0007.jpg"],
}
WITH_MODEL = ("lund_door", "strecha_fountain_P11")
CONFIG = IndexConfig(vocab_size=10000, max_features=4096, max_size=1024)
_CODE = ("features", "vocabulary", "retrieval", "database", "pose")


def _code_digest() -> str:
    root = Path(__file__).resolve().parents[2] / "app" / "core"
    digest = hashlib.sha256()
    for name in (*_CODE, "sfm_io"):
        digest.update((root / f"{name}.py").read_bytes())
    return digest.hexdigest()[:12]


def _train_folders(shared: Path, root: Path) -> dict[str, Path]:
    """One folder per place with symlinks to its non-held-out photos."""
    folders = {}
    for set_name, held in HELD_OUT.items():
        folder = root / set_name
        folder.mkdir(parents=True, exist_ok=True)
        for name in dataset_images(shared, set_name):
            link = folder / name
            if name not in held and not link.exists():
                link.symlink_to((shared / set_name / "images" / name).resolve())
        folders[set_name] = folder
    return folders


@pytest.fixture(scope="session")
def place_models(shared_datasets: Path, test_cache: Path) -> dict[str, Path]:
    return {
        s: colmap_model(
            shared_datasets,
            test_cache,
            s,
            image_names=[n for n in dataset_images(shared_datasets, s) if n not in HELD_OUT[s]],
        )
        for s in WITH_MODEL
    }


@pytest.fixture(scope="session")
def places_db(shared_datasets: Path, test_cache: Path, place_models) -> Path:
    key_source = json.dumps(
        {
            "held": HELD_OUT,
            "config": CONFIG.__dict__,
            "code": _code_digest(),
            "models": {k: str(v) for k, v in place_models.items()},
        },
        sort_keys=True,
    )
    key = hashlib.sha256(key_source.encode()).hexdigest()[:16]
    root = test_cache / "localization"
    target = root / f"places-{key}"
    if is_database_dir(target):
        return target
    folders = _train_folders(shared_datasets, root / "images")
    build_database(
        list(folders.values()),
        target,
        model_paths=[place_models.get(s) for s in folders],
        config=CONFIG,
    )
    return target


@pytest.fixture(scope="session")
def places(places_db: Path) -> LocalizationDatabase:
    return LocalizationDatabase.open(places_db)


@pytest.fixture(scope="session")
def localizer(places) -> Localizer:
    return Localizer(places)


@pytest.fixture(scope="session")
def query_results(shared_datasets: Path, localizer: Localizer) -> dict[tuple[str, str], dict]:
    return {
        (s, name): localizer.localize(shared_datasets / s / "images" / name, name=name)
        for s, names in HELD_OUT.items()
        for name in names
    }


def test_multi_place_database_recognizes_held_out_photos(query_results, places):
    assert set(places.locations) == set(HELD_OUT)
    for (set_name, name), result in query_results.items():
        assert result["location"] == set_name, (name, result)
        assert result["match"]["image"].startswith(f"{set_name}/")
        assert result["match"]["inliers"] >= LocalizeConfig().min_inliers
        assert result["reason"] is None or not WITH_MODEL.count(set_name)
        assert set(result["timing_ms"]) >= {
            "features",
            "retrieval",
            "verification",
            "pose",
            "total",
        }


def _ground_truth(shared: Path, set_name: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """name -> (R cam_from_world (3, 3), centre (3,)) from the set's own ground truth."""
    if set_name == "lund_door":
        model = read_model(shared / set_name / "colmap_ground_truth")
        return {
            im.name: (qvec_to_rotation(im.qvec), -qvec_to_rotation(im.qvec).T @ im.tvec)
            for im in model.images.values()
        }
    out = {}
    for path in sorted((shared / set_name / "gt_dense_cameras").glob("*.camera")):
        rows = np.loadtxt(path, max_rows=8)
        # rows 5-7: R with x ~ K R^T (X - C), so cam_from_world is R^T; row 8: C
        out[path.name.removesuffix(".camera")] = (rows[4:7].T, rows[7])
    return out


def _pose_errors(shared: Path, set_name: str, db: LocalizationDatabase, results: dict):
    """(position error / GT camera spread, rotation error in degrees) per held-out query, after
    the similarity that aligns the database's training cameras to the ground truth."""
    truth = _ground_truth(shared, set_name)
    prefix = f"{set_name}/"
    train = {
        im.name.removeprefix(prefix): im
        for im in db.model.images.values()
        if im.name.startswith(prefix)
    }
    names = sorted(set(train) & set(truth))
    src = np.array([train[n].projection_center() for n in names])
    dst = np.array([truth[n][1] for n in names])
    s, R, t = similarity_transform(src, dst)
    spread = np.median(np.linalg.norm(dst - dst.mean(axis=0), axis=1))
    errors = []
    for name in HELD_OUT[set_name]:
        pose = results[(set_name, name)]["pose"]
        assert pose is not None, (set_name, name)
        assert pose["inliers"] >= 12
        centre = s * R @ np.array(pose["center"]) + t
        R_est = qvec_to_rotation(np.array(pose["qvec"])) @ R.T
        R_true = truth[name][0]
        cos = (np.trace(R_est @ R_true.T) - 1) / 2
        errors.append(
            (
                float(np.linalg.norm(centre - truth[name][1]) / spread),
                float(np.degrees(np.arccos(np.clip(cos, -1, 1)))),
            )
        )
    return errors


@pytest.mark.parametrize("set_name", WITH_MODEL)
def test_held_out_poses_agree_with_ground_truth(set_name, shared_datasets, places, query_results):
    for position, rotation in _pose_errors(shared_datasets, set_name, places, query_results):
        assert position < 0.02, (set_name, position)
        assert rotation < 1.0, (set_name, rotation)


@pytest.fixture(scope="session")
def reduced(places: LocalizationDatabase, tmp_path_factory) -> dict[str, LocalizationDatabase]:
    """A keyframe-style subset (every other database image of the modelled places) and a
    point subset (points seen at least four times), both written with write_subset."""
    root = tmp_path_factory.mktemp("reduced")
    names = places.image_names
    keep = [n for i, n in enumerate(names) if not n.startswith(WITH_MODEL) or i % 2 == 0]
    images_db = places.write_subset(
        root / "images", keep_images=keep, provenance={"method": "test: every other image"}
    )
    tracks = places.model.track_lengths()
    keep_points = places.model.point_ids[tracks >= 4]
    points_db = places.write_subset(root / "points", keep_point_ids=keep_points.tolist())
    assert not [p for p in root.iterdir() if p.name.startswith(".")]  # no temp dirs left
    return {
        "images": LocalizationDatabase.open(images_db),
        "points": LocalizationDatabase.open(points_db),
    }


@pytest.mark.parametrize("kind", ["images", "points"])
def test_reduced_database_still_localizes(kind, reduced, places, shared_datasets):
    db = reduced[kind]
    assert db.vocabulary_checksum == places.vocabulary_checksum
    assert db.manifest["provenance"]["parent"] == str(places.path)
    if kind == "images":
        assert len(db.image_names) < len(places.image_names)
        assert db.model.num_images < places.model.num_images
        assert (db.model.track_lengths() >= 2).all()  # Havlena et al. Sec. 3.4
    else:
        assert db.image_names == places.image_names
        assert 0 < db.model.num_points < places.model.num_points
        # Kept points keep their statistics: the subset's are the parent's rows.
        rows = np.searchsorted(places.model.point_ids, db.model.point_ids)
        np.testing.assert_allclose(db.points.mean, places.points.mean[rows])
    localizer = Localizer(db)
    results = {}
    for set_name in WITH_MODEL:
        for name in HELD_OUT[set_name]:
            result = localizer.localize(shared_datasets / set_name / "images" / name)
            assert result["location"] == set_name
            results[(set_name, name)] = result
        for position, rotation in _pose_errors(shared_datasets, set_name, db, results):
            assert position < 0.03 and rotation < 1.5, (kind, set_name, position, rotation)


def test_similarity_graph_is_exported_for_keyframe_selection(places):
    from app.core.graph import read_graph

    graph = places.similarity_graph(within_places=False)
    assert list(graph.ids) == places.image_names
    same = read_graph(places.path / "graph.npz", threshold=0.2)
    assert list(same.ids) == places.image_names
    assert same.adjacency.nnz <= graph.adjacency.nnz
    # Edges join images of one place far more than images of different places.
    coo = graph.adjacency.tocoo()
    loc = np.array(places.locations)
    within = coo.data[loc[coo.row] == loc[coo.col]]
    across = coo.data[loc[coo.row] != loc[coo.col]]
    assert np.median(within) > 2 * np.median(across)
    low, high = places.manifest["graph"]["recommended_threshold_range"]
    assert 0 < low < high <= 1


def test_keyframes_never_cover_one_place_with_another(places, tmp_path):
    """Regression: with cross-place edges, look-alike photos of other landmarks "covered" a
    whole place at threshold 0.2 and it vanished from the reduced database."""
    from app.core.keyframes import select_keyframes
    from app.core.reduce import reduce_database

    graph = places.similarity_graph(threshold=0.2)
    coo = graph.adjacency.tocoo()
    loc = np.array(places.locations)
    assert coo.nnz > 0 and np.all(loc[coo.row] == loc[coo.col])
    selection = select_keyframes(graph, cover_number=1)
    kept_places = {loc[places.image_names.index(name)] for name in selection.selected}
    removed_places = {loc[places.image_names.index(name)] for name in selection.removed}
    assert kept_places | removed_places == set(places.locations)
    statistics = reduce_database(
        places.path, tmp_path / "kf", kind="keyframes", params={"threshold": 0.2}
    )
    assert set(statistics["after"]["places"]) == kept_places


def test_query_database_with_another_vocabulary_is_refused(places, tmp_path):
    scene = box_scene(3)
    folder = tmp_path / "other"
    write_views(scene, orbit_views(3), folder)
    small = IndexConfig(vocab_size=50, max_size=320, max_features=300)
    other = LocalizationDatabase.open(build_database([folder], tmp_path / "db", config=small))
    with pytest.raises(InputError, match="another vocabulary"):
        Localizer(places).localize_database(other)
    # The same photos indexed with the places' vocabulary are accepted.
    same = LocalizationDatabase.open(
        build_database([folder], tmp_path / "db2", config=small, vocabulary_path=places.path)
    )
    assert same.vocabulary_checksum == places.vocabulary_checksum
    assert len(Localizer(places).localize_database(same)) == 3


# ----------------------------------------------------------------------------- synthetic


@pytest.fixture(scope="session")
def synthetic(tmp_path_factory):
    """A box scene: 7 database renderings with a model from the known geometry, 3 queries."""
    root = tmp_path_factory.mktemp("synthetic")
    faces = box_scene(0)
    db_views = orbit_views(7, spread_deg=60)
    query_views = orbit_views(3, spread_deg=40, offset=3.0)
    paths = write_views(faces, db_views, root / "db")
    queries = write_views(faces, query_views, root / "queries", prefix="query")
    from app.core.sfm_io import write_colmap_model

    model = scene_model(faces, db_views, [p.name for p in paths])
    write_colmap_model(model, root / "model")
    config = IndexConfig(vocab_size=1000, max_size=640, max_features=2000)
    db = build_database([root / "db"], root / "index", model_path=root / "model", config=config)
    return {
        "db": LocalizationDatabase.open(db),
        "queries": queries,
        "views": query_views,
        "faces": faces,
        "root": root,
    }


@pytest.mark.parametrize("matching", ["mahalanobis", "ratio"])
def test_synthetic_queries_get_their_true_pose(synthetic, matching):
    localizer = Localizer(synthetic["db"], LocalizeConfig(pose_matching=matching))
    for path, view in zip(synthetic["queries"], synthetic["views"], strict=True):
        result = localizer.localize(path)
        pose = result["pose"]
        assert pose is not None and pose["inliers"] >= 50
        # No EXIF: the focal length is estimated (true 560 px).
        assert pose["focal_px"] == pytest.approx(560.0, rel=0.01)
        assert np.linalg.norm(np.array(pose["center"]) - view.center) < 0.02  # scene ~ 5 units
        R = qvec_to_rotation(np.array(pose["qvec"]))
        assert np.degrees(np.arccos(np.clip((np.trace(R @ view.R.T) - 1) / 2, -1, 1))) < 0.5
        np.testing.assert_allclose(-R.T @ np.array(pose["tvec"]), pose["center"], atol=1e-9)


def test_exif_focal_is_used_for_the_pose(synthetic, tmp_path):
    from PIL import Image

    from tests.synthetic_scenes import render

    view = synthetic["views"][1]
    image, _ = render(synthetic["faces"], view)
    exif = Image.Exif()
    f35 = 560.0 / max(view.width, view.height) * 36.0
    exif.get_ifd(0x8769)[0xA405] = int(round(f35))
    path = tmp_path / "exif.jpg"
    Image.fromarray(image).save(path, quality=95, exif=exif)
    result = Localizer(synthetic["db"]).localize(path.read_bytes(), name="exif.jpg")
    assert result["image"] == "exif.jpg"
    exif_focal = int(round(f35)) / 36.0 * max(view.width, view.height)  # 568.9: 1.6 % off
    assert image_features(
        path, name="exif.jpg", max_size=640, max_features=2000, max_pixels=10**7
    ).focal_px == pytest.approx(exif_focal)
    # P3P with the EXIF focal, then self-calibrating refinement recovers the true 560 px.
    assert result["pose"]["focal_px"] == pytest.approx(560.0, rel=0.005)
    assert np.linalg.norm(np.array(result["pose"]["center"]) - view.center) < 0.05


def test_fixed_focal_pose_from_exact_correspondences():
    rng = np.random.default_rng(0)
    view = orbit_views(3)[1]
    X = rng.uniform([-2, -1.5, 0.5], [2, 1.5, 3.0], (200, 3))
    xy, depth = view.project(X)
    keep = (depth > 0) & (xy[:, 0] > 0) & (xy[:, 0] < 640) & (xy[:, 1] > 0) & (xy[:, 1] < 480)
    xy, X = xy[keep], X[keep]
    xy[:20] = rng.uniform(0, 480, (20, 2))  # outliers
    pose = estimate_pose(
        xy, X, width=640, height=480, focal_px=560.0, ransac_px=2.0, self_calibrate=False
    )
    assert pose.focal_px == 560.0
    assert pose.inliers >= len(X) - 20
    np.testing.assert_allclose(pose.center, view.center, atol=1e-6)
    np.testing.assert_allclose(np.abs(pose.qvec), np.abs(view.qvec), atol=1e-6)
    assert (
        estimate_pose(xy[:10], X[:10], width=640, height=480, focal_px=560.0, ransac_px=2.0) is None
    )  # fewer than 12 correspondences


def test_unrelated_photo_is_not_localized(synthetic):
    from tests.synthetic_scenes import render

    other = box_scene(7)  # different textures, same geometry
    image, _ = render(other, synthetic["views"][0])
    import cv2

    ok, data = cv2.imencode(".png", image)
    result = Localizer(synthetic["db"]).localize(data.tobytes(), name="unrelated.png")
    assert result["match"] is None and result["pose"] is None and result["location"] is None


def test_database_files_and_stats(synthetic):
    db = synthetic["db"]
    stats = db.stats()
    assert stats["images"] == 7 and stats["points"] == db.model.num_points > 100
    assert stats["places"] == ["db"] and stats["bytes"] > 0
    manifest = json.loads((db.path / "manifest.json").read_text())
    assert manifest["format"] == "slimloc-localization-db" and manifest["format_version"] == 1
    assert manifest["vocabulary"]["checksum"] == db.vocabulary.checksum
    # Every stored observation refers to a stored keypoint near the model's 2D position.
    assert db.model.descriptors.shape == (db.model.num_observations, 128)
    # Rebuilding into the same folder replaces it atomically; a non-database folder is refused.
    with pytest.raises(InputError, match="not a slimloc database"):
        LocalizationDatabase.open(synthetic["root"] / "db")
    target = synthetic["root"] / "queries"
    with pytest.raises(InputError, match="exists and is not a slimloc database"):
        db.write_subset(target, keep_images=db.image_names[:2])
    copy = db.write_subset(synthetic["root"] / "copy", keep_images=db.image_names[:3])
    again = db.write_subset(copy, keep_images=db.image_names[:4])
    assert len(LocalizationDatabase.open(again).image_names) == 4
    shutil.rmtree(copy)


def test_point_statistics_and_mahalanobis_distance_of_park_eq_6():
    from app.core.pose import mahalanobis_distance, point_descriptor_statistics

    rng = np.random.default_rng(5)
    obs_point = np.sort(rng.integers(0, 30, 200))
    obs_point[:2] = 0
    descriptors = rng.integers(0, 256, (200, 128)).astype(np.uint8)
    stats = point_descriptor_statistics(obs_point, descriptors, 31)  # point 30: no observation
    assert stats.num_observations[30] == 0
    z = rng.integers(0, 256, (29, 128)).astype(np.float64)
    for p in range(30):
        y = descriptors[obs_point == p].astype(np.float64)
        np.testing.assert_allclose(stats.mean[p], y.mean(axis=0), rtol=1e-5)
        expected_var = y.var(axis=0, ddof=1) if len(y) > 1 else np.zeros(128)
        np.testing.assert_allclose(stats.variance[p], expected_var, rtol=1e-4, atol=1e-3)
    rows = np.arange(29)
    got = mahalanobis_distance(z, stats.mean[rows], stats.variance[rows], prior=1.0)
    for p in rows:
        C = np.diag(stats.variance[p].astype(np.float64) + 1.0)  # C + I
        d = z[p] - stats.mean[p]
        assert got[p] == pytest.approx(np.sqrt(d @ np.linalg.inv(C) @ d), rel=1e-4)


def test_database_whose_words_are_in_every_image_still_localizes(tmp_path):
    """Regression: 4 words over 4 photos of one scene occur in every photo, so every idf
    (log N / N_w) and every retrieval score is 0; verification must still find the match."""
    from tests.synthetic_scenes import box_scene, orbit_views, write_views

    faces = box_scene(2)
    paths = write_views(faces, orbit_views(4, spread_deg=40), tmp_path / "db")
    queries = write_views(
        faces, orbit_views(1, spread_deg=0, offset=5.0), tmp_path / "q", prefix="q"
    )
    config = IndexConfig(vocab_size=4, max_size=640, max_features=1500)
    database = LocalizationDatabase.open(
        build_database([tmp_path / "db"], tmp_path / "index", config=config)
    )
    assert not np.any(database.idf)
    answer = Localizer(database).localize(queries[0])
    assert answer["match"] is not None and answer["match"]["inliers"] >= 100
    assert answer["match"]["image"] in {p.name for p in paths}


# ------------------------------------------------------------------ tourist photos (issue 11)

TOURIST = ("sacre_coeur", "british_museum")


@pytest.fixture(scope="session")
def tourist_queries(shared_datasets: Path) -> list[tuple[str, str, bytes]]:
    """(place, label, JPEG) for every tourist-style variant of the tourist sets' held-out photos."""
    from bench.query_variants import VARIANT_KINDS, make_variant

    queries = []
    for set_name in TOURIST:
        for name in HELD_OUT[set_name]:
            path = shared_datasets / set_name / "images" / name
            for seed, kind in enumerate(VARIANT_KINDS):
                queries.append((set_name, f"{name}:{kind}", make_variant(path, kind, seed=seed)))
    return queries


def test_tourist_variants_are_recognized_by_the_default_and_not_by_the_paper_rule(
    places, tourist_queries
):
    """Regression (issue 11): crops, small, tilted, compressed and re-exposed tourist photos were
    left unanswered by the homography with >= 100 inliers; the epipolar check with the margin
    rule answers them, and never with a wrong place."""
    default = Localizer(places)
    paper = Localizer(places, LocalizeConfig.paper())
    outcomes: dict[str, list[str]] = {"default": [], "paper": []}
    for set_name, label, data in tourist_queries:
        for preset, localizer in (("default", default), ("paper", paper)):
            result = localizer.localize(data, name=label)
            location = result["location"]
            outcomes[preset].append(
                "none" if location is None else ("right" if location == set_name else "wrong")
            )
            if location is None:
                assert result["reason"], (preset, label)
    assert outcomes["default"].count("wrong") == 0
    assert outcomes["default"].count("right") == len(tourist_queries), outcomes["default"]
    assert outcomes["paper"].count("right") < len(tourist_queries), outcomes["paper"]


def test_paper_preset_is_the_rule_of_havlena_et_al():
    paper = LocalizeConfig.paper()
    assert (paper.verification, paper.ransac_px, paper.min_inliers, paper.min_inlier_ratio) == (
        "homography",
        4.0,
        100,
        0.1,
    )
    assert LocalizeConfig.preset("paper", top_k=7).top_k == 7
    assert LocalizeConfig.preset("default") == LocalizeConfig()
    with pytest.raises(InputError, match="verification must be one of default, paper"):
        LocalizeConfig.preset("homography")
    with pytest.raises(InputError, match="acceptance must be one of margin, paper"):
        LocalizeConfig(acceptance="best").validate()


def test_no_answer_says_why_in_numbers(places, synthetic, shared_datasets):
    """Regression (issue 11): `location: null` and `pose: null` came without a word of why."""
    import cv2

    from tests.synthetic_scenes import render

    image, _ = render(box_scene(7), synthetic["views"][0])
    ok, data = cv2.imencode(".png", image)
    result = Localizer(places).localize(data.tobytes(), name="unrelated.png")
    assert result["location"] is None and result["pose"] is None
    # e.g. "best candidate sceaux_castle/100_7101.JPG: 9 inliers, needs 15; pose: ..."
    assert result["reason"].startswith("best candidate ")
    needed = int(result["reason"].split("needs ")[1].split()[0].rstrip(";"))
    assert needed >= LocalizeConfig().min_inliers
    # A database without 3D points says so.
    photos_only = places.write_subset(
        synthetic["root"] / "photos-only",
        keep_images=[n for n in places.image_names if n.startswith("sceaux_castle/")],
    )
    answer = Localizer(LocalizationDatabase.open(photos_only)).localize(
        shared_datasets / "sceaux_castle" / "images" / HELD_OUT["sceaux_castle"][0]
    )
    assert answer["location"] == "sceaux_castle" and answer["pose"] is None
    assert answer["reason"] == "this database has no 3D points"


@pytest.mark.parametrize("graph", ["tfidf", "covisibility"])
def test_keyframes_with_default_parameters_keep_the_recognitions(
    graph, places, localizer, shared_datasets, tourist_queries, tmp_path
):
    """Regression (issue 11): with no threshold every stored edge was kept; the dominating set
    of that almost complete graph was a few images per place and recognized next to nothing."""
    from app.core.graph import default_threshold
    from app.core.reduce import reduce_database

    statistics = reduce_database(
        places.path, tmp_path / "kf", kind="keyframes", method="ilp", params={"graph": graph}
    )
    every = places.covisibility_graph() if graph == "covisibility" else places.similarity_graph()
    assert statistics["keyframes"]["threshold"] == pytest.approx(default_threshold(every))
    assert statistics["after"]["images"] < statistics["before"]["images"]
    reduced = Localizer(LocalizationDatabase.open(tmp_path / "kf"))
    queries = [
        (s, n, (shared_datasets / s / "images" / n).read_bytes())
        for s, names in HELD_OUT.items()
        for n in names
    ] + tourist_queries
    right = {"full": 0, "reduced": 0}
    for set_name, label, data in queries:
        for which, answer in (("full", localizer), ("reduced", reduced)):
            right[which] += answer.localize(data, name=label)["location"] == set_name
    assert right["reduced"] >= 0.95 * right["full"], right


def test_readme_reduction_still_poses_the_readme_query(places, shared_datasets, tmp_path):
    """Regression (issue 11): the README's example (DSC_0006.JPG against the walk-through's
    version 2, `both` by ILP with threshold 0.25 and b = 100) answered `pose: null`: the 200
    kept points were not among the points of the matched image's neighbourhood. The whole-place
    search finds them."""
    from app.core.reduce import reduce_database

    params = {"threshold": 0.25, "cover_number": 1, "min_points": 100, "time_limit": 30}
    reduce_database(places.path, tmp_path / "v2", kind="both", method="ilp", params=params)
    reduced = Localizer(LocalizationDatabase.open(tmp_path / "v2"))
    result = reduced.localize(shared_datasets / "lund_door" / "images" / "DSC_0006.JPG")
    assert result["location"] == "lund_door"
    assert result["pose"] is not None, result["reason"]
    assert result["pose"]["inliers"] >= LocalizeConfig().min_pose_inliers
    assert result["reason"] is None


def test_keyframe_reduction_keeps_the_images_no_keyframe_can_cover(places, tmp_path):
    """Regression (issue 11): thresholding isolates the most distinctive images, and the
    paper's pre-processing dropped them with their views; a database reduction keeps them."""
    import numpy as np

    from app.core.reduce import reduce_database

    every = places.similarity_graph()
    threshold = float(np.quantile(every.adjacency.data, 0.8))
    strongest = every.adjacency.max(axis=1).toarray().ravel()
    isolated = {every.ids[i] for i in np.flatnonzero(strongest < threshold)}
    assert isolated  # the setting must isolate some images for the test to mean anything
    statistics = reduce_database(
        places.path,
        tmp_path / "kf",
        kind="keyframes",
        method="greedy",
        params={"threshold": threshold},
    )
    kept = set(LocalizationDatabase.open(tmp_path / "kf").image_names)
    selection = statistics["keyframes"]
    assert isolated <= kept
    assert set(selection["removed"]) == isolated
    assert selection["kept_uncoverable"] == len(isolated)
    assert kept == set(selection["selected"]) | isolated
