"""SfM model readers and writer, checked against pycolmap and against files written from a model."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pycolmap
import pytest

from app.core.errors import InputError
from app.core.sfm_io import (
    CAMERA_MODELS,
    SfmModel,
    quaternion_to_rotation,
    read_model,
    rotation_to_quaternion,
    select_points,
    submodel,
    write_colmap_model,
)
from tests.sfm_cache import colmap_model

FLIP = np.diag([1.0, -1.0, -1.0])


@pytest.fixture(scope="module")
def lund_gt(shared_datasets: Path) -> Path:
    return shared_datasets / "lund_door" / "colmap_ground_truth"


@pytest.fixture(scope="module")
def lund_model(lund_gt: Path) -> SfmModel:
    return read_model(lund_gt)


@pytest.fixture(scope="module")
def lund_subset(lund_model: SfmModel) -> SfmModel:
    """A quarter of the points (all images): enough for the text-format round trips."""
    return select_points(lund_model, lund_model.point_ids[::4])


def same_rotation(q1: np.ndarray, q2: np.ndarray) -> bool:
    return np.allclose(quaternion_to_rotation(q1), quaternion_to_rotation(q2), atol=1e-9)


def assert_matches_pycolmap(model: SfmModel, folder: Path, n_points: int = 150) -> None:
    """Counts, every pose and camera, a sample of tracks and 2D positions agree with pycolmap."""
    recon = pycolmap.Reconstruction(str(folder))
    assert model.num_points == recon.num_points3D()
    assert model.num_observations == recon.compute_num_observations()
    assert sorted(model.images) == sorted(recon.images)
    for image_id, image in recon.images.items():
        pose = image.cam_from_world()
        ours = model.images[image_id]
        assert ours.name == image.name and ours.camera_id == image.camera_id
        x, y, z, w = pose.rotation.quat
        assert same_rotation(ours.qvec, np.array([w, x, y, z]))
        assert np.allclose(ours.tvec, pose.translation)
    for camera_id, camera in recon.cameras.items():
        ours = model.cameras[camera_id]
        assert ours.model == camera.model.name
        assert (ours.width, ours.height) == (camera.width, camera.height)
        assert np.allclose(ours.params, camera.params)
    index = {int(pid): k for k, pid in enumerate(model.point_ids)}
    starts = np.searchsorted(model.obs_point, np.arange(model.num_points + 1))
    rng = np.random.default_rng(0)
    sample = rng.choice(model.point_ids, min(n_points, model.num_points), replace=False)
    for point_id in sample.tolist():
        point = recon.points3D[point_id]
        k = index[point_id]
        assert np.allclose(model.xyz[k], point.xyz)
        assert np.array_equal(model.rgb[k], point.color)
        rows = slice(starts[k], starts[k + 1])
        ours = sorted(zip(model.obs_image_id[rows].tolist(), model.obs_keypoint[rows].tolist(),
                          strict=True))  # fmt: skip
        theirs = sorted((e.image_id, e.point2D_idx) for e in point.track.elements)
        assert ours == theirs
        for image_id, kp, xy in zip(model.obs_image_id[rows], model.obs_keypoint[rows],
                                    model.obs_xy[rows], strict=True):  # fmt: skip
            assert np.allclose(xy, recon.images[int(image_id)].points2D[int(kp)].xy)


def assert_same_model(a: SfmModel, b: SfmModel) -> None:
    assert sorted(a.images) == sorted(b.images)
    for image_id in a.images:
        ia, ib = a.images[image_id], b.images[image_id]
        assert ia.name == ib.name and same_rotation(ia.qvec, ib.qvec)
        assert np.allclose(ia.tvec, ib.tvec)
    order_a, order_b = np.argsort(a.point_ids), np.argsort(b.point_ids)
    assert np.array_equal(a.point_ids[order_a], b.point_ids[order_b])
    assert np.allclose(a.xyz[order_a], b.xyz[order_b])
    assert np.array_equal(a.rgb[order_a], b.rgb[order_b])
    for model in (a, b):
        assert np.all(np.diff(model.obs_point) >= 0)  # observations sorted by point

    def observations(m: SfmModel) -> np.ndarray:
        rows = np.column_stack(
            [m.point_ids[m.obs_point], m.obs_image_id, m.obs_keypoint, m.obs_xy * 1e6]
        )
        return rows[np.lexsort(rows.T[::-1])]

    assert np.allclose(observations(a), observations(b))


def test_text_ground_truth_matches_pycolmap(lund_model: SfmModel, lund_gt: Path) -> None:
    assert (lund_model.num_images, lund_model.num_points) == (12, 11_384)
    assert lund_model.num_observations == 73_327
    assert_matches_pycolmap(lund_model, lund_gt)


def test_binary_round_trip_opens_in_pycolmap(lund_model: SfmModel, tmp_path: Path) -> None:
    out = tmp_path / "model"
    write_colmap_model(lund_model, out)
    assert sorted(p.name for p in out.iterdir()) == ["cameras.bin", "images.bin", "points3D.bin"]
    assert_matches_pycolmap(lund_model, out, n_points=50)
    assert_same_model(lund_model, read_model(out))
    # Rewriting replaces the folder atomically; nothing temporary is left beside it.
    write_colmap_model(select_points(lund_model, lund_model.point_ids[:10]), out)
    assert read_model(out).num_points == 10
    assert [p.name for p in tmp_path.iterdir()] == ["model"]


def test_pycolmap_built_model_round_trips(shared_datasets: Path, test_cache: Path, tmp_path):  # noqa: ANN001
    folder = colmap_model(shared_datasets, test_cache, "lund_door")
    model = read_model(folder)
    assert_matches_pycolmap(model, folder, n_points=60)
    write_colmap_model(model, tmp_path / "copy")
    assert_same_model(model, read_model(tmp_path / "copy"))
    recon = pycolmap.Reconstruction(str(tmp_path / "copy"))
    assert recon.num_points3D() == model.num_points
    # Keypoints survive: the written images keep every feature of the database.
    assert recon.images[1].num_points2D() == model.images[1].keypoints.shape[0]


def test_camera_model_table_matches_pycolmap() -> None:
    for model_id, (name, n_params) in CAMERA_MODELS.items():
        camera = pycolmap.Camera.create_from_model_name(1, name, 1.0, 10, 10)
        assert int(camera.model.value) == model_id
        assert camera.params.size == n_params


def test_rotation_quaternion_round_trip() -> None:
    rng = np.random.default_rng(1)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q *= np.sign(q[0])
        assert np.allclose(rotation_to_quaternion(quaternion_to_rotation(q)), q, atol=1e-9)


def write_bundler(model: SfmModel, folder: Path) -> Path:
    """bundle.out v0.3 + list.txt of a SIMPLE_RADIAL model with centred principal points."""
    ids = sorted(model.images)
    index = {image_id: k for k, image_id in enumerate(ids)}
    lines = ["# Bundle file v0.3", f"{len(ids)} {model.num_points}"]
    names = []
    for image_id in ids:
        image = model.images[image_id]
        f, _, _, k = (float(v) for v in model.cameras[image.camera_id].params)
        rotation = FLIP @ quaternion_to_rotation(image.qvec)
        lines.append(f"{f!r} {k!r} 0")
        lines.extend(" ".join(repr(float(v)) for v in row) for row in rotation)
        lines.append(" ".join(repr(float(v)) for v in FLIP @ image.tvec))
        names.append(f"{image.name} 0 {f!r}")
    starts = np.searchsorted(model.obs_point, np.arange(model.num_points + 1))
    for p in range(model.num_points):
        lines.append(" ".join(repr(float(v)) for v in model.xyz[p]))
        lines.append(" ".join(str(int(v)) for v in model.rgb[p]))
        views = [str(starts[p + 1] - starts[p])]
        for o in range(starts[p], starts[p + 1]):
            camera = model.cameras[model.images[int(model.obs_image_id[o])].camera_id]
            x = float(model.obs_xy[o, 0] - camera.params[1])
            y = float(camera.params[2] - model.obs_xy[o, 1])
            views.append(f"{index[int(model.obs_image_id[o])]} {model.obs_keypoint[o]} {x!r} {y!r}")
        lines.append(" ".join(views))
    (folder / "bundle.out").write_text("\n".join(lines) + "\n")
    (folder / "list.txt").write_text("\n".join(names) + "\n")
    return folder / "bundle.out"


def write_nvm(model: SfmModel, path: Path, copies: int = 1) -> Path:
    ids = sorted(model.images)
    index = {image_id: k for k, image_id in enumerate(ids)}
    block = [str(len(ids))]
    for image_id in ids:
        image = model.images[image_id]
        f, _, _, k = model.cameras[image.camera_id].params
        centre = image.projection_center()
        values = [f, *image.qvec, *centre, -k / f**2, 0]
        block.append(image.name + " " + " ".join(repr(float(v)) for v in values))
    block.append(str(model.num_points))
    starts = np.searchsorted(model.obs_point, np.arange(model.num_points + 1))
    for p in range(model.num_points):
        parts = [repr(float(v)) for v in model.xyz[p]] + [str(int(v)) for v in model.rgb[p]]
        parts.append(str(starts[p + 1] - starts[p]))
        for o in range(starts[p], starts[p + 1]):
            camera = model.cameras[model.images[int(model.obs_image_id[o])].camera_id]
            x, y = (float(v) for v in model.obs_xy[o] - camera.params[1:3])
            parts.append(f"{index[int(model.obs_image_id[o])]} {model.obs_keypoint[o]} {x!r} {y!r}")
        block.append(" ".join(parts))
    text = ["NVM_V3", ""] + (block + [""]) * copies + ["0", ""]
    path.write_text("\n".join(text))
    return path


def test_bundler_reader_agrees_with_colmap(
    lund_subset: SfmModel, shared_datasets: Path, tmp_path: Path
) -> None:
    bundle = write_bundler(lund_subset, tmp_path)
    model = read_model(bundle, image_dir=shared_datasets / "lund_door" / "images")
    by_name = model.image_id_by_name()
    assert sorted(by_name) == sorted(lund_subset.image_names())
    for image in lund_subset.images.values():
        ours = model.images[by_name[image.name]]
        assert same_rotation(ours.qvec, image.qvec) and np.allclose(ours.tvec, image.tvec)
        camera, reference = model.cameras[ours.camera_id], lund_subset.cameras[image.camera_id]
        assert (camera.width, camera.height) == (reference.width, reference.height)
        assert camera.model == "RADIAL"
        assert np.allclose(camera.params, [*reference.params, 0.0])
    assert np.allclose(model.xyz, lund_subset.xyz)
    assert np.array_equal(model.obs_point, lund_subset.obs_point)
    names = np.array([model.images[i].name for i in model.obs_image_id])
    assert np.array_equal(names, [lund_subset.images[i].name for i in lund_subset.obs_image_id])
    assert np.array_equal(model.obs_keypoint, lund_subset.obs_keypoint)
    assert np.allclose(model.obs_xy, lund_subset.obs_xy)


def test_bundler_without_images_infers_a_frame_holding_the_observations(
    lund_subset: SfmModel, tmp_path: Path
) -> None:
    model = read_model(write_bundler(lund_subset, tmp_path))
    for camera in model.cameras.values():
        assert camera.width <= 1296 + 2 and camera.height <= 1936 + 2
    assert np.all(model.obs_xy >= 0)


def test_nvm_reader_agrees_with_colmap_for_one_and_two_models(
    lund_subset: SfmModel, shared_datasets: Path, tmp_path: Path
) -> None:
    images = shared_datasets / "lund_door" / "images"
    model = read_model(write_nvm(lund_subset, tmp_path / "one.nvm"), image_dir=images)
    by_name = model.image_id_by_name()
    for image in lund_subset.images.values():
        ours = model.images[by_name[image.name]]
        assert same_rotation(ours.qvec, image.qvec) and np.allclose(ours.tvec, image.tvec)
        assert np.allclose(model.cameras[ours.camera_id].params,
                           lund_subset.cameras[image.camera_id].params)  # fmt: skip
    assert np.allclose(model.xyz, lund_subset.xyz)
    assert np.allclose(model.obs_xy, lund_subset.obs_xy)
    assert np.array_equal(model.obs_keypoint, lund_subset.obs_keypoint)
    two = read_model(write_nvm(lund_subset, tmp_path / "two.nvm", copies=2), image_dir=images)
    assert two.num_images == 2 * lund_subset.num_images
    assert two.num_points == 2 * lund_subset.num_points
    assert two.num_observations == 2 * lund_subset.num_observations


def test_submodel_keeps_points_still_seen_twice(lund_model: SfmModel, tmp_path: Path) -> None:
    keep = sorted(lund_model.images)[::2]
    reduced = submodel(lund_model, keep)
    assert sorted(reduced.images) == keep
    assert set(np.unique(reduced.obs_image_id)) <= set(keep)
    lengths = np.bincount(reduced.obs_point, minlength=reduced.num_points)
    assert lengths.min() >= 2
    in_kept = np.isin(lund_model.obs_image_id, keep)
    expected = np.count_nonzero(np.bincount(lund_model.obs_point[in_kept]) >= 2)
    assert reduced.num_points == expected
    write_colmap_model(reduced, tmp_path / "sub")
    assert pycolmap.Reconstruction(str(tmp_path / "sub")).num_points3D() == expected
    with pytest.raises(InputError, match="not in the model"):
        submodel(lund_model, [999])


def test_select_points_carries_tracks_and_descriptors(lund_model: SfmModel) -> None:
    rng = np.random.default_rng(2)
    descriptors = rng.integers(0, 255, (lund_model.num_observations, 128), dtype=np.uint8)
    model = SfmModel(**{**lund_model.__dict__, "descriptors": descriptors})
    wanted = rng.choice(model.point_ids, 300, replace=False)
    reduced = select_points(model, wanted)
    assert sorted(reduced.point_ids.tolist()) == sorted(wanted.tolist())
    full_lengths = np.bincount(model.obs_point, minlength=model.num_points)
    position = {int(p): k for k, p in enumerate(model.point_ids)}
    assert np.array_equal(
        np.bincount(reduced.obs_point, minlength=reduced.num_points),
        full_lengths[[position[int(p)] for p in reduced.point_ids]],
    )
    key = {(int(p), int(i), int(k)): d.tobytes() for p, i, k, d in zip(
        model.point_ids[model.obs_point], model.obs_image_id, model.obs_keypoint, descriptors,
        strict=True)}  # fmt: skip
    for p, i, k, d in zip(reduced.point_ids[reduced.obs_point], reduced.obs_image_id,
                          reduced.obs_keypoint, reduced.descriptors, strict=True):  # fmt: skip
        assert key[(int(p), int(i), int(k))] == d.tobytes()
    with pytest.raises(InputError, match="not in the model"):
        select_points(model, [-5])


def test_truncated_binary_file_names_the_file(lund_model: SfmModel, tmp_path: Path) -> None:
    out = tmp_path / "model"
    write_colmap_model(lund_model, out)
    for name in ("points3D.bin", "images.bin", "cameras.bin"):
        broken = tmp_path / f"broken-{name}"
        shutil.copytree(out, broken)
        data = (broken / name).read_bytes()
        (broken / name).write_bytes(data[: len(data) // 2])
        with pytest.raises(InputError, match=rf"{name}: truncated"):
            read_model(broken)


def test_malformed_text_and_bundle_files_name_file_and_line(lund_gt: Path, tmp_path: Path):  # noqa: ANN001
    broken = tmp_path / "text"
    shutil.copytree(lund_gt, broken)
    lines = (broken / "points3D.txt").read_text().splitlines()
    lines[10] = "17 1.0 2.0 oops"
    (broken / "points3D.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"points3D\.txt:11: expected POINT3D_ID"):
        read_model(broken)
    bundle = tmp_path / "bundle.out"
    bundle.write_text("# Bundle file v0.3\n1 0\n500 0 0\n1 0 0\n0 1 x\n0 0 1\n0 0 0\n")
    with pytest.raises(InputError, match=r"bundle\.out:5: expected"):
        read_model(bundle)
    nvm = tmp_path / "model.nvm"
    nvm.write_text("NVM_V3\n\n1\nimg.jpg 500 1 0 0 0 0 0 0 0 0\n1\n0 0 0 1 2 3 1 4 0 1 2\n")
    with pytest.raises(InputError, match=r"model\.nvm:6: point 0 refers to a camera"):
        read_model(nvm)


def test_folder_that_is_not_a_model(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(InputError, match="is not an SfM model"):
        read_model(tmp_path)
    with pytest.raises(InputError, match="unknown model file type"):
        read_model(tmp_path / "notes.txt")
