"""The user's path through the API, on each backend with real worker processes: upload, index,
reduce (each kind and method), poll, list versions, download, localize."""

from __future__ import annotations

import hashlib
import io
import tarfile
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.api.conftest import REDUCTIONS, SACRE_COEUR_IMAGES, jpeg
from tests.sfm_cache import dataset_images


def test_upload_answers_201_with_a_queued_index_job(uploaded_dataset: dict[str, Any]) -> None:
    assert uploaded_dataset["status"] in ("queued", "running", "succeeded")
    assert uploaded_dataset["job_id"]
    assert uploaded_dataset["model_format"] == "colmap"
    assert {p["name"]: p["images"] for p in uploaded_dataset["places"]} == {
        "lund_door": 12,
        "sacre_coeur": SACRE_COEUR_IMAGES,
    }


def test_indexed_dataset(indexed_dataset: dict[str, Any], client: TestClient) -> None:
    assert indexed_dataset["images"] == 12 + SACRE_COEUR_IMAGES
    assert indexed_dataset["progress"] == 1.0
    assert indexed_dataset["errors"] == []
    # The COLMAP model's points survive indexing (some may be dropped, never invented).
    assert 1000 < indexed_dataset["points"] <= 20000
    listed = client.get("/datasets", params={"status": "succeeded"}).json()
    assert indexed_dataset["id"] in [d["id"] for d in listed["items"]]
    assert listed["total"] >= 1


@pytest.mark.parametrize(("kind", "method"), [(k, m) for k, m, _ in REDUCTIONS])
def test_reduction_succeeds(
    kind: str, method: str, reductions: dict[tuple[str, str], dict[str, Any]]
) -> None:
    job = reductions[(kind, method)]
    assert job["status"] == "succeeded", job["error"]
    assert job["progress"] == 1.0 and job["error"] is None
    result = job["result"]
    assert result["database"] == "landmarks" and result["version"] >= 1
    assert result["checksum"].startswith("sha256:") and result["size_bytes"] > 0
    stats = result["statistics"]
    before, after = stats["before"], stats["after"]
    if kind in ("keyframes", "both"):
        assert 1 <= after["images"] <= before["images"]
    else:
        assert after["images"] == before["images"]
    if kind in ("points", "both"):
        assert 0 < after["points"] < before["points"]
    assert stats["lower_bound"] is None or stats["lower_bound"] <= _size(stats, kind) + 1e-6
    if method == "exact":
        assert stats["optimal"] is True


def _size(stats: dict[str, Any], kind: str) -> float:
    return stats["after"]["points"] if kind != "keyframes" else stats["after"]["images"]


def test_covisibility_graph_reduction(reductions: dict[tuple[str, str], dict[str, Any]]) -> None:
    statistics = reductions[("both", "greedy")]["result"]["statistics"]
    assert statistics["params"]["graph"] == "covisibility"
    keyframes = statistics["keyframes"]
    # sacre_coeur has no model, so none of its photos has a co-visibility edge: the database
    # keeps each as its own keyframe beside the keyframes of lund_door (issue 11).
    assert keyframes["size"] >= 1
    assert keyframes["kept_uncoverable"] >= SACRE_COEUR_IMAGES
    assert keyframes["kept_images"] == keyframes["size"] + keyframes["kept_uncoverable"]
    assert keyframes["kept_images"] == statistics["after_keyframes"]["images"]


def test_ilp_is_never_larger_than_greedy(reductions: dict[tuple[str, str], dict[str, Any]]) -> None:
    def after(kind: str, method: str, what: str) -> int:
        return reductions[(kind, method)]["result"]["statistics"]["after"][what]

    assert after("keyframes", "ilp", "images") <= after("keyframes", "greedy", "images")
    assert after("points", "ilp", "points") <= after("points", "greedy", "points")


def test_versions_are_distinct_and_listed(
    client: TestClient, reductions: dict[tuple[str, str], dict[str, Any]]
) -> None:
    numbers = sorted(job["result"]["version"] for job in reductions.values())
    assert numbers == list(range(numbers[0], numbers[0] + len(REDUCTIONS)))
    listed = client.get("/databases/landmarks/versions").json()
    # Newest first, as every list (issue 14: versions came oldest first, jobs newest first).
    assert [v["version"] for v in listed["items"]][: len(numbers)] == numbers[::-1]
    databases = client.get("/databases").json()["items"]
    created = [d["created_at"] for d in databases]
    assert created == sorted(created, reverse=True)
    entry = next(d for d in databases if d["name"] == "landmarks")
    assert entry["latest_version"] == max(v["version"] for v in listed["items"])


def test_manifest_and_download(
    client: TestClient,
    indexed_dataset: dict[str, Any],
    reductions: dict[tuple[str, str], dict[str, Any]],
) -> None:
    job = reductions[("keyframes", "ilp")]
    version = job["result"]["version"]
    manifest = client.get(f"/databases/landmarks/versions/{version}").json()
    assert manifest["dataset_id"] == indexed_dataset["id"]
    assert manifest["job_id"] == job["id"]
    assert (manifest["kind"], manifest["method"]) == ("keyframes", "ilp")
    assert manifest["params"]["cover_number"] == 1
    assert manifest["statistics"]["after"] == job["result"]["statistics"]["after"]
    assert (manifest["checksum"], manifest["size_bytes"]) == (
        job["result"]["checksum"],
        job["result"]["size_bytes"],
    )

    response = client.get(f"/databases/landmarks/versions/{version}/archive")
    assert response.status_code == 200
    assert response.headers["content-type"] == "application/gzip"
    # Recompute the content checksum from the downloaded files (sha256sum-style lines over
    # every file but the manifest, sorted by path) and their size: what was stored is what
    # comes back.
    lines, size = [], 0
    with tarfile.open(fileobj=io.BytesIO(response.content), mode="r:gz") as archive:
        top = f"landmarks-v{version}/"
        for member in archive.getmembers():
            assert member.name.startswith(top.rstrip("/"))
            if not member.isfile() or member.name == top + "version.json":
                continue
            data = archive.extractfile(member).read()  # type: ignore[union-attr]
            lines.append((member.name[len(top) :], hashlib.sha256(data).hexdigest()))
            size += len(data)
    text = "".join(f"{digest}  {path}\n" for path, digest in sorted(lines))
    assert manifest["checksum"] == "sha256:" + hashlib.sha256(text.encode()).hexdigest()
    assert manifest["size_bytes"] == size


def test_localize_a_photo(
    client: TestClient, shared_datasets: Path, reductions: dict[tuple[str, str], dict[str, Any]]
) -> None:
    # A lund_door photo at another resolution than the database's: must be recognised as
    # lund_door by the full-model reduction and by the latest version (no version given).
    photo = jpeg(shared_datasets / "lund_door" / "images" / "DSC_0006.JPG", 1000)
    version = reductions[("points", "ilp")]["result"]["version"]
    response = client.post(
        "/localize",
        files={"image": ("query.jpg", photo, "image/jpeg")},
        data={"database": "landmarks", "version": str(version)},
    )
    assert response.status_code == 200, response.text
    answer = response.json()
    assert (answer["database"], answer["version"]) == ("landmarks", version)
    assert answer["location"] == "lund_door"
    assert answer["match"]["image"].startswith("lund_door/")
    assert answer["pose"] is not None and answer["pose"]["inliers"] >= 12
    assert answer["timing_ms"]["total"] > 0

    latest = client.post(
        "/localize",
        files={"image": ("query.jpg", photo, "image/jpeg")},
        data={"database": "landmarks"},
    ).json()
    listed = client.get("/databases/landmarks/versions").json()["items"]
    assert latest["version"] == max(v["version"] for v in listed)
    assert latest["location"] == "lund_door"

    # The paper's preset is a form field away, and it answers with the same contract.
    paper = client.post(
        "/localize",
        files={"image": ("query.jpg", photo, "image/jpeg")},
        data={"database": "landmarks", "version": str(version), "verification": "paper"},
    )
    assert paper.status_code == 200, paper.text
    # The same photo at another scale: a homography holds exactly, the paper's rule accepts it.
    assert paper.json()["location"] == "lund_door", paper.json()
    assert paper.json()["match"]["inliers"] >= 100


def test_localize_says_why_there_is_no_pose(
    client: TestClient, shared_datasets: Path, reductions: dict[tuple[str, str], dict[str, Any]]
) -> None:
    """Regression (issue 11): `pose: null` came without a word of why. sacre_coeur has no
    model in this dataset, so its photo has a place and the reason there is no pose."""
    name = dataset_images(shared_datasets, "sacre_coeur")[0]
    photo = jpeg(shared_datasets / "sacre_coeur" / "images" / name, 800)
    version = reductions[("keyframes", "greedy")]["result"]["version"]
    answer = client.post(
        "/localize",
        files={"image": (name, photo, "image/jpeg")},
        data={"database": "landmarks", "version": str(version)},
    ).json()
    assert answer["location"] == "sacre_coeur", answer
    assert answer["pose"] is None
    assert answer["reason"] == "pose: sacre_coeur has no 3D points in this database"


def test_localize_draws_its_match_from_the_api_alone(
    client: TestClient, shared_datasets: Path, reductions: dict[tuple[str, str], dict[str, Any]]
) -> None:
    """What the web page shows: the inlier pairs (asked for) and the matched database photo."""
    import cv2
    import numpy as np
    from PIL import Image

    lund = shared_datasets / "lund_door" / "images"
    photo = jpeg(lund / "DSC_0006.JPG", 1000)
    version = reductions[("keyframes", "greedy")]["result"]["version"]
    answer = client.post(
        "/localize",
        files={"image": ("query.jpg", photo, "image/jpeg")},
        data={"database": "landmarks", "version": str(version), "inlier_keypoints": "true"},
    ).json()
    match = answer["match"]
    pairs = match["inlier_keypoints"]
    query, stored = np.array(pairs["query"]), np.array(pairs["database"])
    assert query.shape == stored.shape == (min(match["inliers"], 300), 2)
    with Image.open(io.BytesIO(photo)) as image:
        assert pairs["query_size"] == list(image.size)
    original = lund / match["image"].split("/", 1)[1]
    with Image.open(original) as image:
        assert pairs["database_size"] == list(image.size)
    # They are two-view inliers of the epipolar verification (RANSAC at 1.5 px of the working
    # resolution, at most 1024 px on the long side), in each photo's own pixels: one
    # fundamental matrix, fitted here independently (8-point, all pairs), holds for them.
    # Which photo matched depends on the keyframes that the reduction kept: it need not be the
    # query's own photo (a homography held only for that one, and failed on another machine's
    # SfM model, whose keyframes left DSC_0006 out).
    fundamental, _ = cv2.findFundamentalMat(query, stored, cv2.FM_8POINT)
    ones = np.ones((len(query), 1))
    from_query = np.hstack([query, ones]) @ fundamental.T  # epipolar lines in the stored photo
    from_stored = np.hstack([stored, ones]) @ fundamental  # and in the query
    residual = np.abs(np.sum(np.hstack([stored, ones]) * from_query, axis=1))
    distance = 0.5 * (
        residual / np.linalg.norm(from_query[:, :2], axis=1)
        + residual / np.linalg.norm(from_stored[:, :2], axis=1)
    )
    scale = max(pairs["database_size"]) / 1024
    assert np.median(distance) < 4 * scale, (match["image"], np.median(distance))
    # Without asking, the answer stays as small as before.
    plain = client.post(
        "/localize",
        files={"image": ("query.jpg", photo, "image/jpeg")},
        data={"database": "landmarks", "version": str(version)},
    ).json()
    assert plain["match"]["inlier_keypoints"] is None

    url = f"/databases/landmarks/versions/{version}/images/{match['image']}"
    response = client.get(url, params={"max_size": 256})
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "image/jpeg"
    with Image.open(io.BytesIO(response.content)) as served, Image.open(original) as image:
        assert max(served.size) == 256
        expected = image.convert("RGB")
        expected.thumbnail((256, 256))
        assert served.size == expected.size
        difference = np.abs(np.asarray(served, float) - np.asarray(expected, float)).mean()
        assert difference < 8  # the same photo, JPEG-compressed again
    for name in ("lund_door/NOT_THERE.JPG", "%2E%2E/%2E%2E/slimloc.db"):
        missing = client.get(f"/databases/landmarks/versions/{version}/images/{name}")
        assert missing.status_code == 404 and missing.json()["error"]["field"] == "image"
    too_small = client.get(url, params={"max_size": 0})
    assert too_small.status_code == 422 and too_small.json()["error"]["field"] == "max_size"


def test_top_view_puts_cameras_where_the_model_has_them(
    client: TestClient, reductions: dict[tuple[str, str], dict[str, Any]]
) -> None:
    """GET .../top-view against the version's own model read independently (scipy rotations)."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    from app.core.sfm_io import read_model
    from app.models import Version

    version = reductions[("keyframes", "greedy")]["result"]["version"]
    response = client.get(f"/databases/landmarks/versions/{version}/top-view?place=lund_door")
    assert response.status_code == 200, response.text
    view = response.json()
    with client.app.state.session_factory() as session:  # type: ignore[attr-defined]
        path = session.query(Version).filter_by(name="landmarks", version=version).one().path
    model = read_model(Path(path) / "model")
    images = {i: im for i, im in model.images.items() if im.name.startswith("lund_door/")}
    observed = np.isin(model.obs_image_id, list(images))
    assert view["points_total"] == len(np.unique(model.obs_point[observed]))
    assert len(view["points"]) == min(view["points_total"], 4000)
    basis = np.array(view["basis"])
    assert np.allclose(basis @ basis.T, np.eye(2), atol=1e-5)
    rotations = {
        i: Rotation.from_quat(np.roll(im.qvec, -1)).as_matrix() for i, im in images.items()
    }
    up = np.mean([-R[1] for R in rotations.values()], axis=0)
    assert np.allclose(basis @ up, 0, atol=1e-5)  # the ground plane is level with the cameras
    expected = {images[i].name: basis @ (-R.T @ images[i].tvec) for i, R in rotations.items()}
    assert {c["image"] for c in view["cameras"]} == set(expected)
    for camera in view["cameras"]:
        assert np.allclose(camera["position"], expected[camera["image"]], atol=2e-3)
    (u0, v0), (u1, v1) = view["bounds"]
    for u, v in expected.values():
        assert u0 - 1e-3 <= u <= u1 + 1e-3 and v0 - 1e-3 <= v <= v1 + 1e-3

    unknown = client.get(f"/databases/landmarks/versions/{version}/top-view?place=nowhere")
    assert unknown.status_code == 422 and unknown.json()["error"]["field"] == "place"
    assert "lund_door" in unknown.json()["error"]["message"]
    missing = client.get("/databases/landmarks/versions/999/top-view")
    assert missing.status_code == 404 and missing.json()["error"]["field"] == "version"


def test_localize_sacre_coeur_held_out(
    client: TestClient, shared_datasets: Path, reductions: dict[tuple[str, str], dict[str, Any]]
) -> None:
    # A sacre_coeur photo the database has (downscaled differently) is that place, not lund_door.
    name = dataset_images(shared_datasets, "sacre_coeur")[0]
    photo = jpeg(shared_datasets / "sacre_coeur" / "images" / name, 800)
    version = reductions[("points", "greedy")]["result"]["version"]
    answer = client.post(
        "/localize",
        files={"image": (name, photo, "image/jpeg")},
        data={"database": "landmarks", "version": str(version)},
    ).json()
    assert answer["location"] == "sacre_coeur", answer


def test_preview_png(client: TestClient, reductions: dict[tuple[str, str], dict[str, Any]]) -> None:
    version = reductions[("both", "greedy")]["result"]["version"]
    first = client.get(f"/databases/landmarks/versions/{version}/preview.png")
    assert first.status_code == 200, first.text
    assert first.headers["content-type"] == "image/png"
    assert first.content.startswith(b"\x89PNG\r\n\x1a\n")
    # Versions never change, so the rendered preview is cached and served again as is.
    assert client.get(f"/databases/landmarks/versions/{version}/preview.png").content == (
        first.content
    )


def test_list_reductions_by_status_and_page(
    client: TestClient, reductions: dict[tuple[str, str], dict[str, Any]]
) -> None:
    mine = {job["id"] for job in reductions.values()}
    seen: list[str] = []
    offset, total = 0, None
    while total is None or offset < total:
        page = client.get(
            "/reductions", params={"status": "succeeded", "limit": 3, "offset": offset}
        ).json()
        assert set(page) == {"items", "total", "limit", "offset"}
        assert (page["limit"], page["offset"]) == (3, offset)
        assert len(page["items"]) <= 3
        assert all(item["status"] == "succeeded" for item in page["items"])
        seen += [item["id"] for item in page["items"]]
        total, offset = page["total"], offset + 3
    assert len(seen) == len(set(seen)) == total
    assert mine <= set(seen)
    created = [item["created_at"] for item in client.get("/reductions").json()["items"]]
    assert created == sorted(created, reverse=True)
    both = client.get("/reductions", params=[("status", "failed"), ("status", "succeeded")])
    assert both.json()["total"] >= total
    assert not mine & {i["id"] for i in client.get("/reductions?status=queued").json()["items"]}
