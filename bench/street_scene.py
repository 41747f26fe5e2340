"""Synthetic city-scale SfM scenes: streets, photographers along them, points on the facades.

A stand-in for Dubrovnik6K / Rome16K-style models (Li et al., ECCV 2010) when benchmarking
keyframe selection (Havlena et al.) and point-cloud reduction (Park et al.) at scale. The city is a
jittered grid of straight street segments lined by facades on both sides. Photographers gather
around popular spots (a heavy-tailed popularity), stand in the street at eye height and look at a
facade or along the street. A facade point is observed by a camera when it is in front of it,
within its field of view and range, in the street corridor the camera stands in (buildings occlude
everything else) and its feature is detected, with a probability that falls with distance and
obliqueness and varies per point (some points are far more distinctive than others). Only points
observed by at least two cameras are kept, as triangulation requires. The result has the
long-tailed track lengths of real internet-photo models: at Dubrovnik scale (6,000 images,
1.5M points) about 8M observations, ~1,300 per image, ~5 per point.

Everything is vectorized: camera-segment incidences are a dense (F, S) test; for each
(camera, segment, side) the facade interval inside the horizontal field of view is computed in
closed form, so candidate pairs are contiguous ranges of points sorted along each facade, expanded
in bounded chunks (memory stays near the size of the output).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

# Scene constants (metres, radians). Chosen so observation statistics resemble Dubrovnik6K.
BLOCK_LENGTH = 90.0
CAMERAS_PER_METRE = 0.5  # street length grows with the number of images
MAX_RANGE = 60.0
DETECTION_DISTANCE = 30.0
CAMERAS_PER_HOTSPOT = 25
_CHUNK_PAIRS = 2_000_000


@dataclass(frozen=True)
class StreetScene:
    """A synthetic SfM scene.

    ``camera_centres`` (F, 3) world positions; ``camera_rotations`` (F, 3, 3) cam_from_world
    rotations in COLMAP's convention (x right, y down, z forward); ``points`` (P, 3);
    ``visibility`` (F, P) CSR uint8, 1 where image f observes point p (every point seen >= 2
    times); ``focal_px`` (F,) and ``image_size`` (width, height) describe pinhole cameras under
    which each observation projects inside the image.
    """

    camera_centres: np.ndarray
    camera_rotations: np.ndarray
    points: np.ndarray
    visibility: sp.csr_matrix
    focal_px: np.ndarray
    image_size: tuple[int, int]

    @property
    def num_observations(self) -> int:
        return int(self.visibility.nnz)


@dataclass(frozen=True)
class _Streets:
    origin: np.ndarray  # (S, 2)
    direction: np.ndarray  # (S, 2) unit
    length: np.ndarray  # (S,)
    half_width: np.ndarray  # (S,)
    height: np.ndarray  # (S, 2) facade height per side (-1, +1)
    texture: np.ndarray  # (S,) relative point density


def street_scene(
    n_images: int,
    n_points: int,
    *,
    seed: int = 0,
    cameras_per_metre: float = CAMERAS_PER_METRE,
    max_range: float = MAX_RANGE,
    image_size: tuple[int, int] = (1600, 1200),
) -> StreetScene:
    """Generate a street scene with exactly ``n_images`` cameras and ``n_points`` points.

    Every point is observed by at least two cameras. Cameras that end up observing nothing
    (aimed down a cross street the occlusion model hides, or alone at a facade) are re-aimed as
    a repeat shot of a camera that does see points -- adding observations to existing points only
    -- so that very few (typically none) remain empty. Deterministic for a given ``seed``.
    """
    if n_images < 2:
        raise ValueError("n_images must be >= 2")
    if n_points < 1:
        raise ValueError("n_points must be >= 1")
    rng = np.random.default_rng(seed)
    streets = _make_streets(n_images / cameras_per_metre, rng)
    cams = _make_cameras(n_images, streets, rng, image_size)
    pairs = _camera_segment_pairs(cams.centres, streets, max_range)

    kept: list[_Points] = []
    kept_rows: list[np.ndarray] = []
    kept_cols: list[np.ndarray] = []
    have = 0
    oversample = 1.6
    while have < n_points:
        batch = max(int((n_points - have) * oversample) + 16, 64)
        pts = _make_points(batch, streets, cams, image_size, max_range, rng)
        rows, cols = _observations(cams, image_size, streets, pairs, pts, max_range, rng)
        counts = np.bincount(cols, minlength=batch)
        good = np.flatnonzero(counts >= 2)[: n_points - have]
        remap = np.full(batch, -1, dtype=np.int64)
        remap[good] = np.arange(have, have + good.size)
        keep_obs = remap[cols] >= 0
        kept.append(pts.take(good))
        kept_rows.append(rows[keep_obs])
        kept_cols.append(remap[cols[keep_obs]])
        oversample = 1.15 / max(np.count_nonzero(counts >= 2) / batch, 0.02)
        have += good.size
    points = _Points.concat(kept)
    rows = np.concatenate(kept_rows)
    cols = np.concatenate(kept_cols)

    for _ in range(4):
        per_image = np.bincount(rows, minlength=n_images)
        empty = np.flatnonzero(per_image == 0)
        seeing = np.flatnonzero(per_image > 0)
        if empty.size == 0 or seeing.size == 0:
            break
        leaders = rng.choice(seeing, empty.size)
        cams.repeat_shot(empty, leaders, streets, rng)
        sub = _camera_segment_pairs(cams.centres[empty], streets, max_range)
        sub = _Pairs(empty[sub.cam], sub.seg, sub.along, sub.lateral)
        new_rows, new_cols = _observations(cams, image_size, streets, sub, points, max_range, rng)
        rows = np.concatenate([rows, new_rows])
        cols = np.concatenate([cols, new_cols])

    visibility = sp.csr_matrix(
        (np.ones(rows.size, dtype=np.uint8), (rows, cols)), shape=(n_images, n_points)
    )
    visibility.sum_duplicates()
    width, _ = image_size
    return StreetScene(
        camera_centres=cams.centres,
        camera_rotations=cams.rotations,
        points=points.xyz,
        visibility=visibility,
        focal_px=(width / 2) / cams.tan_half,
        image_size=image_size,
    )


def _make_streets(total_length: float, rng: np.random.Generator) -> _Streets:
    # A jittered grid: nodes on a lattice, a segment between lattice neighbours.
    n_side = max(2, math.ceil(math.sqrt(total_length / (2 * BLOCK_LENGTH)) + 1))
    ii, jj = np.meshgrid(np.arange(n_side), np.arange(n_side), indexing="ij")
    nodes = np.stack([ii, jj], axis=-1).reshape(-1, 2) * BLOCK_LENGTH
    nodes = nodes + rng.normal(0.0, 0.12 * BLOCK_LENGTH, nodes.shape)
    index = np.arange(n_side * n_side).reshape(n_side, n_side)
    starts = np.concatenate([index[:-1, :].ravel(), index[:, :-1].ravel()])
    ends = np.concatenate([index[1:, :].ravel(), index[:, 1:].ravel()])
    # Trim to the length the camera density asks for (a compact old town, not a full grid).
    centre = nodes.mean(axis=0)
    mid = 0.5 * (nodes[starts] + nodes[ends])
    order = np.argsort(np.linalg.norm(mid - centre, axis=1) + rng.uniform(0, 30, mid.shape[0]))
    vec = nodes[ends] - nodes[starts]
    length = np.linalg.norm(vec, axis=1)
    n_keep = int(np.searchsorted(np.cumsum(length[order]), total_length)) + 1
    chosen = np.sort(order[: max(1, min(n_keep, order.size))])
    s = chosen.size
    return _Streets(
        origin=nodes[starts[chosen]],
        direction=vec[chosen] / length[chosen, None],
        length=length[chosen],
        half_width=rng.uniform(4.0, 10.0, s),
        height=rng.uniform(8.0, 22.0, (s, 2)),
        texture=rng.lognormal(0.0, 0.6, s),
    )


@dataclass
class _Cameras:
    seg: np.ndarray  # (F,) home street segment
    along: np.ndarray  # (F,) position along it
    lateral: np.ndarray  # (F,) signed offset from its centre line
    height: np.ndarray  # (F,)
    yaw: np.ndarray  # (F,) world heading of the optical axis
    pitch: np.ndarray  # (F,)
    tan_half: np.ndarray  # (F,) tan of half the horizontal field of view
    centres: np.ndarray = None  # type: ignore[assignment]  # (F, 3), derived
    rotations: np.ndarray = None  # type: ignore[assignment]  # (F, 3, 3), derived

    def update_pose(self, streets: _Streets) -> None:
        d = streets.direction[self.seg]
        normal = np.stack([-d[:, 1], d[:, 0]], axis=1)
        xy = streets.origin[self.seg] + self.along[:, None] * d + self.lateral[:, None] * normal
        self.centres = np.column_stack([xy, self.height])
        cy, sy, cp, spitch = (np.cos(self.yaw), np.sin(self.yaw), np.cos(self.pitch),
                              np.sin(self.pitch))  # fmt: skip
        forward = np.column_stack([cy * cp, sy * cp, spitch])
        right = np.column_stack([sy, -cy, np.zeros_like(cy)])
        down = np.cross(forward, right)
        self.rotations = np.stack([right, down, forward], axis=1)  # rows: camera axes in world

    def repeat_shot(
        self, which: np.ndarray, leaders: np.ndarray, streets: _Streets, rng: np.random.Generator
    ) -> None:
        """Move cameras ``which`` to a small step and turn from cameras ``leaders``."""
        k = which.size
        seg = self.seg[leaders]
        self.seg[which] = seg
        self.along[which] = np.clip(
            self.along[leaders] + rng.normal(0, 3.0, k), 0.0, streets.length[seg]
        )
        w = 0.9 * streets.half_width[seg]
        self.lateral[which] = np.clip(self.lateral[leaders] + rng.normal(0, 1.0, k), -w, w)
        self.yaw[which] = self.yaw[leaders] + rng.normal(0, np.radians(12), k)
        self.pitch[which] = self.pitch[leaders] + rng.normal(0, np.radians(4), k)
        self.update_pose(streets)


def _make_cameras(
    n: int, streets: _Streets, rng: np.random.Generator, image_size: tuple[int, int]
) -> _Cameras:
    n_spots = max(1, n // CAMERAS_PER_HOTSPOT)
    spot_seg = rng.choice(streets.length.size, n_spots, p=streets.length / streets.length.sum())
    spot_along = rng.uniform(0, streets.length[spot_seg])
    popularity = rng.lognormal(0.0, 1.0, n_spots)
    spot = rng.choice(n_spots, n, p=popularity / popularity.sum())
    seg = spot_seg[spot]
    along = np.clip(spot_along[spot] + rng.normal(0, 20.0, n), 0.0, streets.length[seg])
    lateral = rng.uniform(-0.7, 0.7, n) * streets.half_width[seg]
    d = streets.direction[seg]
    street_yaw = np.arctan2(d[:, 1], d[:, 0])
    at_facade = rng.random(n) < 0.55
    base = np.where(
        at_facade,
        rng.choice([-0.5 * np.pi, 0.5 * np.pi], n) + rng.normal(0, np.radians(25), n),
        rng.choice([0.0, np.pi], n) + rng.normal(0, np.radians(15), n),
    )
    cams = _Cameras(
        seg=seg,
        along=along,
        lateral=lateral,
        height=rng.normal(1.6, 0.15, n),
        yaw=street_yaw + base,
        pitch=rng.normal(np.radians(10), np.radians(8), n),
        tan_half=np.tan(np.radians(rng.uniform(45.0, 70.0, n)) / 2),
    )
    cams.update_pose(streets)
    # Photographers rarely take one picture: half the images repeat an earlier view.
    follower = np.flatnonzero(rng.random(n) < 0.5)
    follower = follower[follower > 0]
    leader = (rng.random(follower.size) * follower).astype(np.int64)
    cams.repeat_shot(follower, leader, streets, rng)
    return cams


@dataclass(frozen=True)
class _Pairs:
    """(camera, segment) incidences: the camera stands in the segment's extended corridor."""

    cam: np.ndarray
    seg: np.ndarray
    along: np.ndarray  # camera position in the segment frame
    lateral: np.ndarray


def _camera_segment_pairs(centres: np.ndarray, streets: _Streets, max_range: float) -> _Pairs:
    cams: list[np.ndarray] = []
    segs: list[np.ndarray] = []
    alongs: list[np.ndarray] = []
    laterals: list[np.ndarray] = []
    normal = np.stack([-streets.direction[:, 1], streets.direction[:, 0]], axis=1)
    step = max(1, 4_000_000 // max(1, streets.length.size))
    for start in range(0, centres.shape[0], step):
        rel = centres[start : start + step, None, :2] - streets.origin[None]
        a = np.einsum("fsk,sk->fs", rel, streets.direction)
        lat = np.einsum("fsk,sk->fs", rel, normal)
        ok = (
            (np.abs(lat) < streets.half_width[None])
            & (a > -max_range)
            & (a < streets.length[None] + max_range)
        )
        f, s = np.nonzero(ok)
        cams.append(f + start)
        segs.append(s)
        alongs.append(a[f, s])
        laterals.append(lat[f, s])
    return _Pairs(np.concatenate(cams), np.concatenate(segs), np.concatenate(alongs),
                  np.concatenate(laterals))  # fmt: skip


@dataclass(frozen=True)
class _Points:
    xyz: np.ndarray  # (P, 3)
    seg: np.ndarray  # (P,) street segment of the facade
    side: np.ndarray  # (P,) -1 or +1: which side of the street
    along: np.ndarray  # (P,) position along the segment
    quality: np.ndarray  # (P,) distinctiveness of the point's feature, in [0, 1]

    def take(self, index: np.ndarray) -> _Points:
        return _Points(*(getattr(self, f)[index] for f in _POINT_FIELDS))

    @staticmethod
    def concat(parts: list[_Points]) -> _Points:
        return _Points(*(np.concatenate([getattr(p, f) for p in parts]) for f in _POINT_FIELDS))


_POINT_FIELDS = ("xyz", "seg", "side", "along", "quality")


def _make_points(
    n: int,
    streets: _Streets,
    cams: _Cameras,
    image_size: tuple[int, int],
    max_range: float,
    rng: np.random.Generator,
) -> _Points:
    """Points where photographers look: a random pixel ray of a random camera hits a facade.

    SfM points exist only where images see texture, so their density follows the cameras'
    (popular spots get dense, long-tracked points); rays that miss the home street's facades
    (sky, the street ahead, an intersection) are drawn again.
    """
    aspect = image_size[1] / image_size[0]
    parts: list[_Points] = []
    have = 0
    while have < n:
        m = int((n - have) * 1.5) + 16
        cam = rng.integers(0, cams.centres.shape[0], m)
        u = rng.uniform(-1, 1, m) * cams.tan_half[cam]
        v = rng.uniform(-1, 1, m) * cams.tan_half[cam] * aspect
        ray = np.einsum("nji,nj->ni", cams.rotations[cam], np.column_stack([u, v, np.ones(m)]))
        seg = cams.seg[cam]
        d = streets.direction[seg]
        ray_along = ray[:, 0] * d[:, 0] + ray[:, 1] * d[:, 1]
        ray_lat = -ray[:, 0] * d[:, 1] + ray[:, 1] * d[:, 0]
        side = np.where(ray_lat > 0, 1, -1).astype(np.int8)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (side * streets.half_width[seg] - cams.lateral[cam]) / ray_lat
        along = cams.along[cam] + t * ray_along
        xyz = cams.centres[cam] + t[:, None] * ray
        hit = (
            np.isfinite(t)
            & (t > 0)
            & (along > streets.half_width[seg])
            & (along < streets.length[seg] - streets.half_width[seg])
            & (xyz[:, 2] > 0.2)
            & (xyz[:, 2] < streets.height[seg, (side > 0).astype(np.int64)])
            & (t * np.linalg.norm(ray, axis=1) < max_range)
        )
        hit = np.flatnonzero(hit)[: n - have]
        quality = rng.beta(1.5, 1.0, hit.size)
        parts.append(_Points(xyz[hit], seg[hit], side[hit], along[hit], quality))
        have += hit.size
    return _Points.concat(parts)


def _observations(
    cams: _Cameras,
    image_size: tuple[int, int],
    streets: _Streets,
    pairs: _Pairs,
    points: _Points,
    max_range: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """(image, point) observation pairs of ``points`` by the cameras listed in ``pairs``."""
    centres, rotations, tan_half, yaw_world = cams.centres, cams.rotations, cams.tan_half, cams.yaw
    pair_cam, pair_seg, pair_along, pair_lateral = pairs.cam, pairs.seg, pairs.along, pairs.lateral
    pts, seg, side, along_pt = points.xyz, points.seg, points.side, points.along
    group = seg.astype(np.int64) * 2 + (side > 0)
    key = group * 1e6 + along_pt
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    quality = points.quality

    rows_out: list[np.ndarray] = []
    cols_out: list[np.ndarray] = []
    width, height = image_size
    tan_half_v = tan_half * height / width
    seg_yaw = np.arctan2(streets.direction[:, 1], streets.direction[:, 0])
    for side_sign in (-1, 1):
        # Facade interval inside the horizontal field of view: a ray at angle psi from the facade
        # normal hits the facade line at along offset -dy * tan(psi).
        dy = side_sign * streets.half_width[pair_seg] - pair_lateral
        rel_yaw = yaw_world[pair_cam] - seg_yaw[pair_seg]
        towards = np.where(dy > 0, 0.5 * np.pi, -0.5 * np.pi)
        centre = np.angle(np.exp(1j * (rel_yaw - towards)))
        alpha = np.arctan(tan_half[pair_cam])
        lo = np.maximum(centre - alpha, -0.5 * np.pi + 1e-3)
        hi = np.minimum(centre + alpha, 0.5 * np.pi - 1e-3)
        valid = lo < hi
        e1 = -dy * np.tan(lo)
        e2 = -dy * np.tan(hi)
        reach = np.sqrt(np.maximum(max_range**2 - dy**2, 0.0))
        a_lo = pair_along + np.maximum(np.minimum(e1, e2), -reach)
        a_hi = pair_along + np.minimum(np.maximum(e1, e2), reach)
        g = pair_seg.astype(np.int64) * 2 + (side_sign > 0)
        start = np.searchsorted(sorted_key, g * 1e6 + a_lo)
        stop = np.searchsorted(sorted_key, g * 1e6 + a_hi)
        count = np.where(valid, np.maximum(stop - start, 0), 0)
        pairs = np.flatnonzero(count)
        cum = np.cumsum(count[pairs])
        bounds = np.searchsorted(cum, np.arange(_CHUNK_PAIRS, cum[-1] if cum.size else 0,
                                                _CHUNK_PAIRS))  # fmt: skip
        for chunk in np.split(pairs, bounds + 1) if pairs.size else []:
            if chunk.size == 0:
                continue
            c = count[chunk]
            cam = np.repeat(pair_cam[chunk], c)
            offsets = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
            point = order[np.repeat(start[chunk], c) + offsets]
            vec = pts[point] - centres[cam]
            dist = np.sqrt(np.einsum("ni,ni->n", vec, vec))
            # Detection first (cheap, rejects most pairs), the exact projection test after it.
            # Obliqueness: the cosine between the line of sight and the facade normal.
            d_seg = streets.direction[seg[point]]
            cos_normal = np.abs(vec[:, 1] * d_seg[:, 0] - vec[:, 0] * d_seg[:, 1])
            p_detect = quality[point] * np.exp(-dist / DETECTION_DISTANCE)
            p_detect *= np.sqrt(cos_normal / np.maximum(dist, 1e-9))
            maybe = np.flatnonzero((rng.random(cam.size) < p_detect) & (dist < max_range))
            cam, point, vec = cam[maybe], point[maybe], vec[maybe]
            local = np.einsum("nij,nj->ni", rotations[cam], vec)
            z = local[:, 2]
            seen = (
                (z > 0.5)
                & (np.abs(local[:, 0]) < tan_half[cam] * z)
                & (np.abs(local[:, 1]) < tan_half_v[cam] * z)
            )
            rows_out.append(cam[seen])
            cols_out.append(point[seen])
    if not rows_out:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(rows_out), np.concatenate(cols_out)
