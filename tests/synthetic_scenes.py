"""Synthetic scenes with known geometry: textured boxes in front of a textured wall.

Each face is a planar texture (multi-scale noise plus random shapes, which gives SIFT plenty of
repeatable features), rendered into virtual pinhole cameras of known pose with one homography per
face (OpenCV ``warpPerspective``), back faces culled, farther faces drawn first. Pixel
coordinates follow COLMAP's convention (centre of the top-left pixel at (0.5, 0.5)), like
:mod:`app.core.features`.

``scene_model`` turns database renderings into an SfM model without any SfM: keypoints of the
renderings are back-projected onto the known faces, and every such 3D point is observed wherever
it projects unoccluded into the other renderings. The model has no ``database.db``, so building a
database from it exercises the nearest-keypoint association.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np


@dataclass(frozen=True)
class Face:
    """A textured rectangle: ``origin`` + a * ``u`` + b * ``v`` for a, b in [0, 1]."""

    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    texture: np.ndarray  # (T, T) uint8

    @property
    def normal(self) -> np.ndarray:
        n = np.cross(self.u, self.v)
        return n / np.linalg.norm(n)


@dataclass(frozen=True)
class View:
    """A camera: ``K`` (3, 3) (COLMAP pixel convention), ``R``, ``t`` cam_from_world."""

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    width: int
    height: int

    @property
    def center(self) -> np.ndarray:
        return -self.R.T @ self.t

    @property
    def qvec(self) -> np.ndarray:
        """(4,) w, x, y, z of R."""
        m = self.R
        w = np.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2.0
        x = np.copysign(
            np.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2.0, m[2, 1] - m[1, 2]
        )
        y = np.copysign(
            np.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2.0, m[0, 2] - m[2, 0]
        )
        z = np.copysign(
            np.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2.0, m[1, 0] - m[0, 1]
        )
        q = np.array([w, x, y, z])
        return q / np.linalg.norm(q)

    def project(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) pixel positions and (N,) depths of world points (N, 3)."""
        cam = X @ self.R.T + self.t
        uv = cam @ self.K.T
        return uv[:, :2] / uv[:, 2:3], cam[:, 2]


def texture(seed: int, size: int = 768) -> np.ndarray:
    """(size, size) uint8 texture: multi-scale smoothed noise with random discs and bars."""
    rng = np.random.default_rng(seed)
    image = np.zeros((size, size), np.float32)
    for sigma, weight in ((24, 1.0), (8, 0.7), (3, 0.5)):
        noise = rng.standard_normal((size, size)).astype(np.float32)
        image += weight * cv2.GaussianBlur(noise, (0, 0), sigma) * sigma
    image = (image - image.min()) / (np.ptp(image) + 1e-9) * 200 + 20
    for _ in range(120):
        centre = tuple(int(c) for c in rng.integers(0, size, 2))
        colour = float(rng.integers(0, 256))
        if rng.random() < 0.5:
            cv2.circle(image, centre, int(rng.integers(4, 28)), colour, -1)
        else:
            size2 = rng.integers(4, 40, 2)
            end = (centre[0] + int(size2[0]), centre[1] + int(size2[1]))
            cv2.rectangle(image, centre, end, colour, -1)
    return np.clip(image, 0, 255).astype(np.uint8)


def box_scene(seed: int = 0) -> list[Face]:
    """A wall (z = 3) and two boxes standing in front of it, every face normal pointing outwards
    (towards the cameras' half space z < 0 for the wall, away from its box's centre for a box)."""
    wall = Face(
        np.array([-3.0, -2.0, 3.0]), np.array([6.0, 0, 0]), np.array([0, 4.0, 0]), texture(seed)
    )
    faces = [_outward(wall, np.array([0.0, 0.0, -10.0]))]
    boxes = [
        (np.array([-1.6, -0.6, 1.0]), np.array([1.2, 1.4, 1.0])),
        (np.array([0.5, -1.2, 0.3]), np.array([1.0, 1.0, 1.2])),
    ]
    k = 1
    for low, extent in boxes:
        ex, ey, ez = np.diag(extent)
        centre = low + extent / 2
        # front (z = low), left (x = low), right (x = high), top (y = low: y points down)
        for origin, u, v in ((low, ex, ey), (low, ez, ey), (low + ex, ez, ey), (low, ex, ez)):
            face = Face(origin, u, v, texture(seed * 100 + k))
            face_centre = origin + 0.5 * (u + v)
            faces.append(_outward(face, 2 * face_centre - centre))
            k += 1
    return faces


def _outward(face: Face, towards: np.ndarray) -> Face:
    centre = face.origin + 0.5 * (face.u + face.v)
    if np.dot(face.normal, towards - centre) < 0:
        return Face(face.origin + face.u, -face.u, face.v, face.texture)
    return face


def look_at(
    center: np.ndarray,
    target: np.ndarray,
    *,
    width: int = 640,
    height: int = 480,
    focal: float = 560.0,
    roll: float = 0.0,
) -> View:
    """A camera at ``center`` looking at ``target`` (y axis down, as in COLMAP)."""
    forward = target - center
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, np.array([0.0, -1.0, 0.0]))
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    R = np.stack([right, down, forward])
    c, s = np.cos(roll), np.sin(roll)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ R
    K = np.array([[focal, 0, width / 2.0], [0, focal, height / 2.0], [0, 0, 1]])
    return View(K, R, -R @ center, width, height)


def orbit_views(
    n: int, *, radius: float = 5.0, spread_deg: float = 50.0, offset: float = 0.0, **kwargs
) -> list[View]:
    """``n`` cameras on an arc in front of the scene (angles evenly spread, shifted by
    ``offset`` of a step), looking at the scene's centre."""
    target = np.array([0.0, 0.0, 2.0])
    angles = np.radians(np.linspace(-spread_deg / 2, spread_deg / 2, n) + offset)
    views = []
    for i, a in enumerate(angles):
        center = target + radius * np.array([np.sin(a), -0.25 + 0.1 * np.cos(3 * i), -np.cos(a)])
        views.append(look_at(center, target, **kwargs))
    return views


def _cv_shift(d: float) -> np.ndarray:
    return np.array([[1.0, 0, d], [0, 1.0, d], [0, 0, 1.0]])


def _face_homography(face: Face, view: View) -> np.ndarray:
    """Texture pixel (OpenCV convention) -> image pixel (OpenCV convention)."""
    size = face.texture.shape[0]
    M = np.column_stack(
        [view.R @ face.u / size, view.R @ face.v / size, view.R @ face.origin + view.t]
    )
    return _cv_shift(-0.5) @ view.K @ M @ _cv_shift(0.5)


def _visible_faces(faces: list[Face], view: View) -> list[int]:
    visible = []
    for i, face in enumerate(faces):
        centre = face.origin + 0.5 * (face.u + face.v)
        if np.dot(face.normal, view.center - centre) > 0:
            visible.append(i)
    # Painter's order: farthest first.
    depth = [
        np.linalg.norm(faces[i].origin + 0.5 * (faces[i].u + faces[i].v) - view.center)
        for i in visible
    ]
    return [visible[i] for i in np.argsort(depth)[::-1]]


def render(faces: list[Face], view: View) -> tuple[np.ndarray, np.ndarray]:
    """Grayscale rendering (H, W) uint8 and the face id per pixel (H, W) int16 (-1: nothing)."""
    image = np.full((view.height, view.width), 90, np.uint8)
    face_id = np.full((view.height, view.width), -1, np.int16)
    for i in _visible_faces(faces, view):
        H = _face_homography(faces[i], view)
        warped = cv2.warpPerspective(
            faces[i].texture,
            H,
            (view.width, view.height),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
        )
        mask = cv2.warpPerspective(
            np.full(faces[i].texture.shape, 255, np.uint8),
            H,
            (view.width, view.height),
            flags=cv2.INTER_NEAREST,
        )
        inside = mask > 0
        image[inside] = warped[inside]
        face_id[inside] = i
    return image, face_id


def backproject(faces: list[Face], view: View, xy: np.ndarray, face_ids: np.ndarray) -> np.ndarray:
    """(N, 3) world points of pixels ``xy`` (COLMAP convention) on faces ``face_ids`` (N,)."""
    rays = np.column_stack([xy, np.ones(len(xy))]) @ np.linalg.inv(view.K).T @ view.R
    out = np.zeros((len(xy), 3))
    for f in np.unique(face_ids):
        rows = face_ids == f
        face = faces[int(f)]
        n = face.normal
        depth = np.dot(face.origin - view.center, n) / (rays[rows] @ n)
        out[rows] = view.center + depth[:, None] * rays[rows]
    return out


def write_views(
    faces: list[Face],
    views: list[View],
    folder: Path,
    *,
    prefix: str = "view",
    suffix: str = ".png",
) -> list[Path]:
    """Render ``views`` into ``folder`` as ``{prefix}_{i:02d}{suffix}``; returns the paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, view in enumerate(views):
        image, _ = render(faces, view)
        path = folder / f"{prefix}_{i:02d}{suffix}"
        cv2.imwrite(str(path), image)
        paths.append(path)
    return paths


def scene_model(
    faces: list[Face],
    views: list[View],
    names: list[str],
    *,
    max_size: int = 640,
    max_features: int = 2000,
):
    """An SfmModel of the renderings ``views`` (named ``names``) built from the known geometry.

    3D points: SIFT keypoints of every rendering back-projected onto their faces. Observations:
    the point's own keypoint, plus its projection into every other view where it is in the
    frame and its face is the one seen at that pixel. Points seen by fewer than two views are
    dropped. Cameras are SIMPLE_PINHOLE with the true focal length.
    """
    from scipy.spatial import cKDTree

    from app.core.features import extract_sift
    from app.core.sfm_io import Camera, ModelImage, SfmModel

    renders = [render(faces, view) for view in views]
    points, obs = [], []  # obs: (point index, image index, x, y)
    for i, (view, (image, face_id)) in enumerate(zip(views, renders, strict=True)):
        feats = extract_sift(
            image,
            width=view.width,
            height=view.height,
            max_size=max_size,
            max_features=max_features,
        )
        xy = feats.keypoints.astype(np.float64)
        px = np.clip(np.floor(xy).astype(int), 0, [view.width - 1, view.height - 1])
        ids = face_id[px[:, 1], px[:, 0]]
        on_face = ids >= 0
        if points:
            # A keypoint where an existing point already projects is that point, not a new one.
            seen_here = np.array([o[2:] for o in obs if o[1] == i]).reshape(-1, 2)
            if len(seen_here):
                distance, _ = cKDTree(seen_here).query(xy)
                on_face &= distance > 2.0
        X = backproject(faces, view, xy[on_face], ids[on_face])
        f = ids[on_face]
        seen = np.zeros((len(views), len(X)), bool)
        where = np.zeros((len(views), len(X), 2))
        for j, (other, (_, other_ids)) in enumerate(zip(views, renders, strict=True)):
            uv, depth = other.project(X)
            ok = (
                (depth > 0)
                & (uv[:, 0] >= 0)
                & (uv[:, 0] < other.width)
                & (uv[:, 1] >= 0)
                & (uv[:, 1] < other.height)
            )
            px = np.clip(uv.astype(int), 0, [other.width - 1, other.height - 1])
            ok &= other_ids[px[:, 1], px[:, 0]] == f
            seen[j], where[j] = ok, uv
        for k in np.flatnonzero(seen.sum(axis=0) >= 2):
            index = len(points)
            points.append(X[k])
            obs += [(index, j, *where[j, k]) for j in np.flatnonzero(seen[:, k])]
    obs_arr = np.array(obs, dtype=np.float64).reshape(-1, 4)
    cameras, images = {}, {}
    for j, view in enumerate(views):
        cameras[j + 1] = Camera(
            j + 1,
            "SIMPLE_PINHOLE",
            view.width,
            view.height,
            np.array([view.K[0, 0], view.K[0, 2], view.K[1, 2]]),
        )
        images[j + 1] = ModelImage(j + 1, names[j], j + 1, view.qvec, view.t.copy())
    return SfmModel(
        cameras=cameras,
        images=images,
        point_ids=np.arange(1, len(points) + 1, dtype=np.int64),
        xyz=np.array(points).reshape(-1, 3),
        rgb=np.full((len(points), 3), 128, np.uint8),
        obs_point=obs_arr[:, 0].astype(np.int64),
        obs_image_id=obs_arr[:, 1].astype(np.int64) + 1,
        obs_keypoint=np.full(len(obs_arr), -1, np.int64),
        obs_xy=obs_arr[:, 2:4].copy(),
    )
