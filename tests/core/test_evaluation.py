"""Evaluation measures: alignment golden values, pose errors that can fail, counting."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from app.core.errors import InputError
from app.core.evaluation import (
    align_frames,
    camera_center,
    common_images,
    compare_with_ground_truth,
    count_outcomes,
    evaluate_queries,
    is_registered,
    percentiles,
    place_outcome,
    quartiles,
    qvec_to_rotation,
    rotation_angle_deg,
    similarity_transform,
)


def _qvec(R: np.ndarray) -> np.ndarray:
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


@dataclass
class PosedImage:
    name: str
    qvec: np.ndarray
    tvec: np.ndarray


@dataclass
class PosedModel:
    images: dict[int, PosedImage] = field(default_factory=dict)


def _random_similarity(rng: np.random.Generator) -> tuple[float, np.ndarray, np.ndarray]:
    return (
        float(rng.uniform(0.2, 5.0)),
        Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix(),
        rng.normal(size=3) * 10,
    )


def _ring_of_cameras(n: int, rng: np.random.Generator, prefix: str) -> dict[str, tuple]:
    """Cameras on a noisy ring looking at the origin: name -> (R cam_from_world, centre)."""
    cameras = {}
    for i in range(n):
        angle = 2 * np.pi * i / n
        centre = np.array([5 * np.cos(angle), 5 * np.sin(angle), rng.normal() * 0.5])
        R = Rotation.from_euler("xyz", rng.normal(size=3)).as_matrix()
        cameras[f"{prefix}{i:03d}.jpg"] = (R, centre)
    return cameras


def _model(cameras: dict[str, tuple], s=1.0, R_w=None, t_w=None) -> PosedModel:
    """The cameras in the frame X' = s R_w X + t_w."""
    R_w = np.eye(3) if R_w is None else R_w
    t_w = np.zeros(3) if t_w is None else t_w
    model = PosedModel()
    for image_id, (name, (R, centre)) in enumerate(sorted(cameras.items()), start=1):
        R_new = R @ R_w.T
        centre_new = s * R_w @ centre + t_w
        model.images[image_id] = PosedImage(name, _qvec(R_new), -R_new @ centre_new)
    return model


def test_similarity_transform_recovers_a_known_random_similarity() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        s, R, t = _random_similarity(rng)
        src = rng.normal(size=(rng.integers(3, 50), 3))
        dst = s * src @ R.T + t
        s_est, R_est, t_est = similarity_transform(src, dst)
        assert s_est == pytest.approx(s, rel=1e-9)
        np.testing.assert_allclose(R_est, R, atol=1e-9)
        np.testing.assert_allclose(t_est, t, atol=1e-8)
        assert np.linalg.det(R_est) == pytest.approx(1.0)


def test_similarity_transform_matches_opencv_on_noisy_points() -> None:
    rng = np.random.default_rng(2)
    s, R, t = _random_similarity(rng)
    src = rng.normal(size=(200, 3))
    dst = s * src @ R.T + t + rng.normal(scale=0.01, size=(200, 3))
    s_est, R_est, t_est = similarity_transform(src, dst)
    # OpenCV's own Umeyama (estimateAffine3D with force_rotation) returns [R | t] and s.
    transform, scale = cv2.estimateAffine3D(src, dst, force_rotation=True)
    np.testing.assert_allclose(s_est, scale, rtol=1e-6)
    np.testing.assert_allclose(R_est, transform[:, :3], atol=1e-6)
    np.testing.assert_allclose(t_est, transform[:, 3], atol=1e-6)


def test_similarity_transform_never_returns_a_reflection() -> None:
    rng = np.random.default_rng(3)
    src = rng.normal(size=(10, 3))
    dst = src * np.array([1, 1, -1])  # a mirror image: the best proper rotation is still det +1
    _, R, _ = similarity_transform(src, dst)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_similarity_transform_rejects_degenerate_input() -> None:
    with pytest.raises(ValueError):
        similarity_transform(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError):
        similarity_transform(np.ones((5, 3)), np.zeros((5, 3)))


def test_quaternion_centre_and_angle_conventions() -> None:
    R = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    np.testing.assert_allclose(qvec_to_rotation(_qvec(R)), R, atol=1e-12)
    t = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(R @ camera_center(_qvec(R), t) + t, 0, atol=1e-12)
    assert rotation_angle_deg(R, np.eye(3)) == pytest.approx(30.0)


def test_statistics() -> None:
    assert quartiles([]) is None
    assert quartiles([1, 2, 3, 4, 5]) == {"q1": 2.0, "median": 3.0, "q3": 4.0}
    stats = percentiles([10.0] * 9 + [100.0], (50, 90))
    assert stats["p50"] == 10.0 and stats["p90"] == pytest.approx(19.0)
    assert stats["mean"] == pytest.approx(19.0)


def test_place_outcomes_and_registration() -> None:
    assert place_outcome({"location": "a"}, "a") == "correct"
    assert place_outcome({"location": "b"}, "a") == "wrong"
    assert place_outcome({"location": None}, "a") == "none"
    assert place_outcome({"location": "b"}, None) == "unlabelled"
    assert not is_registered({"pose": None})
    assert not is_registered({"pose": {"inliers": 11}})
    assert is_registered({"pose": {"inliers": 12}})
    counts = count_outcomes(["correct", "correct", "wrong", "none"])
    assert counts == {
        "correctly_localized": 2,
        "wrongly_localized": 1,
        "not_localized": 1,
        "localized_unlabelled": 0,
    }


class TableLocalizer:
    """Answers from a fixed table, as a localizer would: the metric is what is under test."""

    def __init__(self, answers: dict[str, dict], database_model: PosedModel):
        self.answers = answers
        self.database = type("Database", (), {"model": database_model})()

    def localize(self, image: Path | bytes, *, name: str | None = None) -> dict:
        answer = dict(self.answers[name])
        answer.setdefault("image", name)
        answer.setdefault("timing_ms", {"total": 5.0})
        return answer


def _scene(seed: int = 0):
    rng = np.random.default_rng(seed)
    database = _ring_of_cameras(12, rng, "db")
    queries = _ring_of_cameras(7, rng, "q")
    s, R_w, t_w = _random_similarity(rng)
    # The database model lives in an arbitrary frame; the ground truth in the world frame.
    db_model = _model(database, s, R_w, t_w)
    truth = _model({**database, **queries})
    answers = {}
    for name, (R, centre) in queries.items():
        R_db = R @ R_w.T
        centre_db = s * R_w @ centre + t_w
        answers[name] = {
            "location": "ring",
            "pose": {"qvec": _qvec(R_db), "tvec": -R_db @ centre_db, "inliers": 50},
        }
    return db_model, truth, answers, queries


def test_poses_in_another_frame_have_zero_error_after_alignment() -> None:
    db_model, truth, answers, queries = _scene()
    names = sorted(queries)
    result = evaluate_queries(
        TableLocalizer(answers, db_model),
        [Path(n) for n in names],
        expected_locations=["ring"] * len(names),
        ground_truth=truth,
    )
    assert result["queries"] == 7 and result["correctly_localized"] == 7
    assert result["registered"] == 7 and result["with_ground_truth"] == 7
    assert result["alignment"]["images"] == 12
    assert result["position_error"]["q3"] < 1e-8
    assert result["rotation_error_deg"]["q3"] < 1e-5


def test_a_deliberately_wrong_ground_truth_produces_large_errors() -> None:
    db_model, truth, answers, queries = _scene()
    # Shuffle which pose belongs to which query in the ground truth: names still match, so
    # alignment succeeds, but every query is now compared with another camera's pose.
    query_ids = [i for i, img in truth.images.items() if img.name.startswith("q")]
    poses = [(truth.images[i].qvec, truth.images[i].tvec) for i in query_ids]
    order = np.roll(np.arange(len(poses)), 3)
    for image_id, k in zip(query_ids, order, strict=True):
        truth.images[image_id].qvec, truth.images[image_id].tvec = poses[k]
    names = sorted(queries)
    result = evaluate_queries(
        TableLocalizer(answers, db_model),
        [Path(n) for n in names],
        expected_locations=["ring"] * len(names),
        ground_truth=truth,
    )
    # Cameras three steps apart on a ring of radius 5 are > 5 units apart.
    assert result["position_error"]["q1"] > 5.0
    assert result["rotation_error_deg"]["median"] > 10.0


def test_counts_add_up_and_unregistered_queries_have_no_error() -> None:
    db_model, truth, answers, queries = _scene(1)
    names = sorted(queries)
    answers[names[0]] = {"location": None, "pose": None}
    answers[names[1]] = {"location": "elsewhere", "pose": None}
    answers[names[2]]["pose"]["inliers"] = 11
    result = evaluate_queries(
        TableLocalizer(answers, db_model),
        [Path(n) for n in names],
        expected_locations=["ring"] * len(names),
        ground_truth=truth,
    )
    assert result["correctly_localized"] == 5
    assert result["wrongly_localized"] == 1 and result["not_localized"] == 1
    assert (
        result["correctly_localized"] + result["wrongly_localized"] + result["not_localized"]
        == result["queries"]
    )
    assert result["registered"] == 4 and result["with_ground_truth"] == 4
    errors = [q["position_error"] for q in result["per_query"]]
    assert errors[:3] == [None, None, None]
    assert result["timing_ms"]["total"]["p50"] == 5.0


def test_ground_truth_with_other_names_is_an_input_error() -> None:
    db_model, truth, answers, queries = _scene()
    renamed = PosedModel(
        {i: PosedImage("other_" + img.name, img.qvec, img.tvec) for i, img in truth.images.items()}
    )
    names = sorted(queries)
    with pytest.raises(InputError, match="ground truth") as error:
        evaluate_queries(
            TableLocalizer(answers, db_model),
            [Path(n) for n in names],
            expected_locations=["ring"] * len(names),
            ground_truth=renamed,
        )
    assert error.value.field == "ground_truth"
    # Database images match but no query does: also an input error.
    database_only = PosedModel(
        {i: img for i, img in truth.images.items() if img.name.startswith("db")}
    )
    with pytest.raises(InputError, match="query"):
        evaluate_queries(
            TableLocalizer(answers, db_model),
            [Path(n) for n in names],
            expected_locations=["ring"] * len(names),
            ground_truth=database_only,
        )


def test_alignment_matches_base_names_and_reports_residual() -> None:
    rng = np.random.default_rng(4)
    cameras = _ring_of_cameras(6, rng, "x")
    truth = _model({f"images/{k}": v for k, v in cameras.items()})
    alignment = align_frames(_model(cameras, 2.0), truth)
    assert alignment.images == 6
    assert alignment.scale == pytest.approx(0.5)
    assert alignment.rms < 1e-9


def test_names_in_different_folders_never_match() -> None:
    pairs = common_images(
        ["castle/0000.jpg", "fountain/0001.jpg", "door/DSC_1.JPG", "x/a.jpg", "y/a.jpg"],
        ["fountain/0000.jpg", "0001.jpg", "DSC_1.JPG", "a.jpg"],
    )
    # castle/0000 is not fountain/0000; the bare a.jpg is claimed twice, so it is ambiguous.
    assert pairs == {"fountain/0001.jpg": "0001.jpg", "door/DSC_1.JPG": "DSC_1.JPG"}


def test_compare_with_another_ground_truth_without_relocalizing() -> None:
    db_model, truth, answers, queries = _scene(2)
    names = sorted(queries)
    result = evaluate_queries(
        TableLocalizer(answers, db_model),
        [Path(n) for n in names],
        expected_locations=["ring"] * len(names),
        ground_truth=truth,
    )
    # The same cameras in metres of another frame: still exact after the similarity.
    cameras = {
        img.name: (qvec_to_rotation(img.qvec), camera_center(img.qvec, img.tvec))
        for img in truth.images.values()
    }
    rotation = Rotation.from_euler("z", 40, degrees=True).as_matrix()
    metric = _model(cameras, 3.0, rotation, np.array([1.0, 2.0, 3.0]))
    again = compare_with_ground_truth(result["per_query"], metric, reference=db_model)
    assert again["with_ground_truth"] == 7
    assert again["position_error"]["q3"] < 1e-8 and again["rotation_error_deg"]["q3"] < 1e-5
    assert again["alignment"]["scale"] == pytest.approx(3.0 * truth_scale(db_model, truth))


def truth_scale(db_model: PosedModel, truth: PosedModel) -> float:
    return align_frames(db_model, truth).scale
