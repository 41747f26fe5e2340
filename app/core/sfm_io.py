"""SfM models in and out: COLMAP (binary/text), Bundler v0.3 and VisualSFM NVM_V3 -> one model.

Every reader returns an :class:`SfmModel` in COLMAP's conventions: ``cam_from_world`` poses
(``x_cam = R(qvec) x_world + tvec``, camera looking down +z, y down), observations in pixels with
the origin at the top-left corner of the image, COLMAP camera model names and parameters.
Observations are flat arrays sorted by point (one row per track element), so that the point-cloud
reduction of Park et al. builds its visibility matrix without a Python loop over observations.

COLMAP binary files are parsed with numpy directly (pycolmap's per-object accessors are far too
slow for a 10M-observation model); the tests check every reader against pycolmap. COLMAP 4.x
models also carry ``rigs``/``frames`` files; their images files still hold each image's
``cam_from_world``, which is what is read here. The writer emits the three classic binary files
(cameras, images, points3D) that every COLMAP version, pycolmap and hloc open; pycolmap 4.x adds
trivial rigs and frames when reading them.
"""

from __future__ import annotations

import os
import shutil
import struct
import tempfile
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from app.core.errors import InputError

# COLMAP camera models: id -> (name, number of parameters). Order fixed by COLMAP's enum.
CAMERA_MODELS: dict[int, tuple[str, int]] = {
    0: ("SIMPLE_PINHOLE", 3),
    1: ("PINHOLE", 4),
    2: ("SIMPLE_RADIAL", 4),
    3: ("RADIAL", 5),
    4: ("OPENCV", 8),
    5: ("OPENCV_FISHEYE", 8),
    6: ("FULL_OPENCV", 12),
    7: ("FOV", 5),
    8: ("SIMPLE_RADIAL_FISHEYE", 4),
    9: ("RADIAL_FISHEYE", 5),
    10: ("THIN_PRISM_FISHEYE", 12),
    11: ("RAD_TAN_THIN_PRISM_FISHEYE", 16),
}
CAMERA_MODEL_IDS = {name: (model_id, n) for model_id, (name, n) in CAMERA_MODELS.items()}
# Bundler/NVM files carry no image size; when the image file is absent it is taken as the
# smallest centred frame holding every observation of the image, rounded up to an even size.
DEFAULT_IMAGE_SIZE_NOTE = "smallest centred frame holding all observations"
_INVALID_POINT3D = np.iinfo(np.uint64).max  # COLMAP's kInvalidPoint3DId (-1 as uint64)


@dataclass
class Camera:
    """One COLMAP camera: ``model`` is a COLMAP model name, ``params`` its parameter vector."""

    camera_id: int
    model: str
    width: int
    height: int
    params: np.ndarray


@dataclass
class ModelImage:
    """A registered image: ``qvec`` (4,) w,x,y,z and ``tvec`` (3,) of ``cam_from_world``.

    ``keypoints`` (K, 2) float64 holds all feature positions of the image when the file has them
    (COLMAP); observations index into it with ``SfmModel.obs_keypoint``.
    """

    image_id: int
    name: str
    camera_id: int
    qvec: np.ndarray
    tvec: np.ndarray
    keypoints: np.ndarray | None = None

    def rotation(self) -> np.ndarray:
        """(3, 3) rotation matrix of ``cam_from_world``."""
        return quaternion_to_rotation(self.qvec)

    def projection_center(self) -> np.ndarray:
        """(3,) camera centre in world coordinates, ``-R^T t``."""
        return -self.rotation().T @ self.tvec


@dataclass
class SfmModel:
    """Cameras, posed images and 3D points with their tracks.

    ``point_ids`` (P,) int64, ``xyz`` (P, 3) float64, ``rgb`` (P, 3) uint8. One row per
    observation (track element), sorted by point: ``obs_point`` (O,) index into ``point_ids``,
    ``obs_image_id`` (O,) image id, ``obs_keypoint`` (O,) keypoint index in that image (-1 when
    unknown), ``obs_xy`` (O, 2) pixel position. ``descriptors`` (O, 128) uint8 per observation
    when known (filled from a COLMAP database by the index builder; carried through here).
    ``point_errors`` (P,) mean reprojection errors when the file has them.
    """

    cameras: dict[int, Camera]
    images: dict[int, ModelImage]
    point_ids: np.ndarray
    xyz: np.ndarray
    rgb: np.ndarray
    obs_point: np.ndarray
    obs_image_id: np.ndarray
    obs_keypoint: np.ndarray
    obs_xy: np.ndarray
    descriptors: np.ndarray | None = None
    point_errors: np.ndarray | None = field(default=None)

    @property
    def num_points(self) -> int:
        return int(self.point_ids.shape[0])

    @property
    def num_observations(self) -> int:
        return int(self.obs_point.shape[0])

    @property
    def num_images(self) -> int:
        return len(self.images)

    def image_ids(self) -> np.ndarray:
        """(F,) int64 image ids in increasing order (the row order of the visibility matrix)."""
        return np.array(sorted(self.images), dtype=np.int64)

    def image_names(self) -> list[str]:
        """Image names in increasing image-id order."""
        return [self.images[i].name for i in sorted(self.images)]

    def image_id_by_name(self) -> dict[str, int]:
        return {image.name: image_id for image_id, image in sorted(self.images.items())}

    def track_lengths(self) -> np.ndarray:
        """(P,) number of observations of each point."""
        return np.bincount(self.obs_point, minlength=self.num_points)

    def observations_per_image(self) -> dict[int, int]:
        ids, counts = np.unique(self.obs_image_id, return_counts=True)
        out = dict.fromkeys(sorted(self.images), 0)
        out.update(zip(ids.tolist(), counts.tolist(), strict=True))
        return out


# ---------------------------------------------------------------------------------------------
# Reading


def read_model(
    path: Path, *, image_list: Path | None = None, image_dir: Path | None = None
) -> SfmModel:
    """Read an SfM model: a COLMAP folder (binary or text), a Bundler ``.out`` or an ``.nvm``.

    A COLMAP folder may hold the model directly or in ``sparse/0`` / ``0``. For Bundler,
    ``image_list`` defaults to the ``list*.txt`` beside the file (Dubrovnik6K/Rome16K layout);
    ``image_dir`` (default: beside the model) is where image files are looked up for their
    sizes. Raises :class:`InputError` naming the file (and line or byte offset) on bad input.
    """
    path = Path(path)
    if path.is_dir():
        folder = _find_colmap_folder(path)
        if folder is None:
            raise InputError(
                f"{path} is not an SfM model: expected cameras/images/points3D .bin or .txt "
                "(a COLMAP model folder), a Bundler .out file or an .nvm file",
                field="model",
            )
        if all((folder / f"{name}.bin").is_file() for name in ("cameras", "images", "points3D")):
            return _read_colmap_binary(folder)
        return _read_colmap_text(folder)
    if not path.is_file():
        raise InputError(f"{path} does not exist", field="model")
    suffix = path.suffix.lower()
    if suffix == ".nvm":
        return _read_nvm(path, image_dir=image_dir)
    if suffix == ".out":
        return _read_bundler(path, image_list=image_list, image_dir=image_dir)
    raise InputError(
        f"{path}: unknown model file type {suffix!r}; accepted: a COLMAP model folder, "
        "a Bundler .out file or an .nvm file",
        field="model",
    )


def _find_colmap_folder(path: Path) -> Path | None:
    for candidate in (path, path / "sparse" / "0", path / "sparse", path / "0"):
        for ext in ("bin", "txt"):
            if all((candidate / f"{n}.{ext}").is_file() for n in ("cameras", "images", "points3D")):
                return candidate
    return None


class _Buffer:
    """Bounds-checked little-endian reads from one binary file, errors naming file and offset."""

    def __init__(self, path: Path):
        self.path = path
        self.data = path.read_bytes()
        self.pos = 0

    def need(self, n: int, what: str) -> None:
        if self.pos + n > len(self.data):
            raise InputError(
                f"{self.path}: truncated or corrupt binary file: {what} at byte {self.pos} needs "
                f"{n} bytes, the file has {len(self.data)}",
                field="model",
            )

    def unpack(self, fmt: str, what: str) -> tuple:
        size = struct.calcsize(fmt)
        self.need(size, what)
        values = struct.unpack_from(fmt, self.data, self.pos)
        self.pos += size
        return values

    def array(self, dtype: np.dtype, count: int, what: str) -> np.ndarray:
        dtype = np.dtype(dtype)
        self.need(dtype.itemsize * count, what)
        out = np.frombuffer(self.data, dtype=dtype, count=count, offset=self.pos)
        self.pos += dtype.itemsize * count
        return out

    def cstring(self, what: str) -> str:
        end = self.data.find(b"\0", self.pos)
        if end < 0:
            self.need(len(self.data) - self.pos + 1, what)
        text = self.data[self.pos : end].decode("utf-8", errors="replace")
        self.pos = end + 1
        return text

    def done(self) -> None:
        if self.pos != len(self.data):
            raise InputError(
                f"{self.path}: corrupt binary file: {len(self.data) - self.pos} unexpected bytes "
                f"after the last record (byte {self.pos})",
                field="model",
            )


_POINT2D_DTYPE = np.dtype([("x", "<f8"), ("y", "<f8"), ("point3D_id", "<u8")])
_POINT_HEADER_DTYPE = np.dtype(
    [("id", "<u8"), ("xyz", "<f8", 3), ("rgb", "u1", 3), ("error", "<f8"), ("n", "<u8")]
)  # 51 bytes, packed
_TRACK_DTYPE = np.dtype([("image_id", "<u4"), ("point2D_idx", "<u4")])


def _read_colmap_binary(folder: Path) -> SfmModel:
    cameras = _read_cameras_binary(folder / "cameras.bin")
    images = _read_images_binary(folder / "images.bin", cameras)
    point_ids, xyz, rgb, errors, obs_point, obs_image, obs_kp = _read_points_binary(
        folder / "points3D.bin"
    )
    return _assemble(folder / "points3D.bin", cameras, images, point_ids, xyz, rgb, errors,
                     obs_point, obs_image, obs_kp)  # fmt: skip


def _read_cameras_binary(path: Path) -> dict[int, Camera]:
    buf = _Buffer(path)
    (count,) = buf.unpack("<Q", "camera count")
    cameras: dict[int, Camera] = {}
    for _ in range(count):
        camera_id, model_id, width, height = buf.unpack("<iiQQ", "camera record")
        if model_id not in CAMERA_MODELS:
            raise InputError(
                f"{path}: unknown camera model id {model_id} at byte {buf.pos - 24}", field="model"
            )
        name, n_params = CAMERA_MODELS[model_id]
        params = buf.array("<f8", n_params, "camera parameters").copy()
        cameras[camera_id] = Camera(camera_id, name, int(width), int(height), params)
    buf.done()
    return cameras


def _read_images_binary(path: Path, cameras: dict[int, Camera]) -> dict[int, ModelImage]:
    buf = _Buffer(path)
    (count,) = buf.unpack("<Q", "image count")
    images: dict[int, ModelImage] = {}
    for _ in range(count):
        start = buf.pos
        values = buf.unpack("<I7dI", "image record")
        name = buf.cstring("image name")
        (n_points,) = buf.unpack("<Q", "number of 2D points")
        points = buf.array(_POINT2D_DTYPE, n_points, f"2D points of image {name!r}")
        image_id, camera_id = int(values[0]), int(values[8])
        if camera_id not in cameras:
            raise InputError(
                f"{path}: image {image_id} ({name!r}, byte {start}) refers to camera {camera_id}, "
                "which cameras.bin does not define",
                field="model",
            )
        images[image_id] = ModelImage(
            image_id=image_id,
            name=name,
            camera_id=camera_id,
            qvec=np.array(values[1:5]),
            tvec=np.array(values[5:8]),
            keypoints=np.column_stack([points["x"], points["y"]]),
        )
    buf.done()
    return images


def _read_points_binary(path: Path) -> tuple[np.ndarray, ...]:
    buf = _Buffer(path)
    (count,) = buf.unpack("<Q", "point count")
    data = buf.data
    header_size = _POINT_HEADER_DTYPE.itemsize
    offsets = np.empty(count, dtype=np.int64)
    lengths = np.empty(count, dtype=np.int64)
    pos = buf.pos
    size = len(data)
    unpack = struct.Struct("<Q").unpack_from
    # Records have variable length: one pass over the headers finds them (the rest is numpy).
    for i in range(count):
        if pos + header_size > size:
            raise InputError(
                f"{path}: truncated binary file: point record {i} of {count} at byte {pos} needs "
                f"{header_size} bytes, the file has {size}",
                field="model",
            )
        (n,) = unpack(data, pos + 43)
        offsets[i] = pos
        lengths[i] = n
        pos += header_size + 8 * n
        if pos > size:
            raise InputError(
                f"{path}: truncated binary file: the track of point record {i} of {count} "
                f"(byte {offsets[i]}) ends at byte {pos}, the file has {size}",
                field="model",
            )
    if pos != size:
        raise InputError(
            f"{path}: corrupt binary file: {size - pos} unexpected bytes after the last point "
            f"(byte {pos})",
            field="model",
        )
    raw = np.frombuffer(data, dtype=np.uint8)
    headers = np.empty(count, dtype=_POINT_HEADER_DTYPE)
    header_bytes = headers.view(np.uint8).reshape(count, header_size)
    step = 200_000
    columns = np.arange(header_size)
    for start in range(0, count, step):
        stop = min(start + step, count)
        header_bytes[start:stop] = raw[offsets[start:stop, None] + columns]
    n_obs = int(lengths.sum())
    obs_point = np.repeat(np.arange(count, dtype=np.int64), lengths)
    rank = np.arange(n_obs, dtype=np.int64) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    track = np.empty(n_obs, dtype=_TRACK_DTYPE)
    track_bytes = track.view(np.uint8).reshape(n_obs, 8)
    columns = np.arange(8)
    step = 1_000_000
    for start in range(0, n_obs, step):
        stop = min(start + step, n_obs)
        first = offsets[obs_point[start:stop]] + header_size + 8 * rank[start:stop]
        track_bytes[start:stop] = raw[first[:, None] + columns]
    return (
        headers["id"].astype(np.int64),
        headers["xyz"].astype(np.float64),
        headers["rgb"].copy(),
        headers["error"].astype(np.float64),
        obs_point,
        track["image_id"].astype(np.int64),
        track["point2D_idx"].astype(np.int64),
    )


def _assemble(
    source: Path,
    cameras: dict[int, Camera],
    images: dict[int, ModelImage],
    point_ids: np.ndarray,
    xyz: np.ndarray,
    rgb: np.ndarray,
    errors: np.ndarray | None,
    obs_point: np.ndarray,
    obs_image: np.ndarray,
    obs_keypoint: np.ndarray,
) -> SfmModel:
    """Look up each observation's 2D position in its image's keypoints; validate references."""
    image_ids = np.array(sorted(images), dtype=np.int64)
    row = np.searchsorted(image_ids, obs_image)
    row_clipped = np.minimum(row, max(image_ids.size - 1, 0))
    unknown = (image_ids.size == 0) | (image_ids[row_clipped] != obs_image)
    if np.any(unknown):
        k = int(np.flatnonzero(unknown)[0])
        raise InputError(
            f"{source}: point {int(point_ids[obs_point[k]])} is observed in image "
            f"{int(obs_image[k])}, which the images file does not define",
            field="model",
        )
    sizes = np.array([images[i].keypoints.shape[0] for i in image_ids], dtype=np.int64)
    base = np.concatenate([[0], np.cumsum(sizes)])
    bad = (obs_keypoint < 0) | (obs_keypoint >= sizes[row])
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{source}: point {int(point_ids[obs_point[k]])} refers to 2D point "
            f"{int(obs_keypoint[k])} of image {int(obs_image[k])}, which has {int(sizes[row[k]])}",
            field="model",
        )
    all_xy = (
        np.concatenate([images[i].keypoints for i in image_ids]) if image_ids.size else
        np.zeros((0, 2))
    )  # fmt: skip
    obs_xy = all_xy[base[row] + obs_keypoint] if obs_keypoint.size else np.zeros((0, 2))
    return SfmModel(
        cameras=cameras,
        images=images,
        point_ids=point_ids,
        xyz=xyz,
        rgb=rgb,
        obs_point=obs_point,
        obs_image_id=obs_image,
        obs_keypoint=obs_keypoint,
        obs_xy=obs_xy,
        point_errors=errors,
    )


def _data_lines(path: Path) -> list[tuple[int, str]]:
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as error:
        raise InputError(f"{path}: cannot read: {error.strerror}", field="model") from error
    return list(enumerate(text.splitlines(), start=1))


def _line_error(path: Path, line_no: int, message: str) -> InputError:
    return InputError(f"{path}:{line_no}: {message}", field="model")


def _read_colmap_text(folder: Path) -> SfmModel:
    cameras = _read_cameras_text(folder / "cameras.txt")
    images = _read_images_text(folder / "images.txt", cameras)
    path = folder / "points3D.txt"
    ids: list[int] = []
    xyz: list[list[float]] = []
    rgb: list[list[int]] = []
    errors: list[float] = []
    tracks: list[np.ndarray] = []
    for line_no, line in _data_lines(path):
        line = line.strip()
        if not line or line[0] == "#":
            continue
        tokens = line.split()
        try:
            if len(tokens) < 8 or (len(tokens) - 8) % 2:
                raise ValueError
            ids.append(int(tokens[0]))
            xyz.append([float(t) for t in tokens[1:4]])
            rgb.append([int(t) for t in tokens[4:7]])
            errors.append(float(tokens[7]))
            tracks.append(np.array(tokens[8:], dtype=np.int64))
        except ValueError:
            raise _line_error(
                path, line_no, "expected POINT3D_ID X Y Z R G B ERROR followed by "
                "(IMAGE_ID POINT2D_IDX) pairs",
            ) from None  # fmt: skip
    lengths = np.array([t.size // 2 for t in tracks], dtype=np.int64)
    flat = np.concatenate(tracks) if tracks else np.zeros(0, np.int64)
    return _assemble(
        path, cameras, images, np.array(ids, dtype=np.int64),
        np.array(xyz, dtype=np.float64).reshape(-1, 3),
        np.array(rgb, dtype=np.uint8).reshape(-1, 3),
        np.array(errors), np.repeat(np.arange(len(ids), dtype=np.int64), lengths),
        flat[0::2], flat[1::2],
    )  # fmt: skip


def _read_cameras_text(path: Path) -> dict[int, Camera]:
    cameras: dict[int, Camera] = {}
    for line_no, line in _data_lines(path):
        line = line.strip()
        if not line or line[0] == "#":
            continue
        tokens = line.split()
        try:
            camera_id, model, width, height = (
                int(tokens[0]),
                tokens[1],
                int(tokens[2]),
                int(tokens[3]),
            )
            params = np.array([float(t) for t in tokens[4:]])
        except (ValueError, IndexError):
            raise _line_error(
                path, line_no, "expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]"
            ) from None
        if model not in CAMERA_MODEL_IDS:
            raise _line_error(path, line_no, f"unknown camera model {model!r}")
        if params.size != CAMERA_MODEL_IDS[model][1]:
            raise _line_error(
                path, line_no,
                f"camera model {model} takes {CAMERA_MODEL_IDS[model][1]} parameters, "
                f"got {params.size}",
            )  # fmt: skip
        cameras[camera_id] = Camera(camera_id, model, width, height, params)
    return cameras


def _read_images_text(path: Path, cameras: dict[int, Camera]) -> dict[int, ModelImage]:
    images: dict[int, ModelImage] = {}
    lines = _data_lines(path)
    i = 0
    while i < len(lines):
        line_no, line = lines[i]
        i += 1
        line = line.strip()
        if not line or line[0] == "#":
            continue
        tokens = line.split()
        try:
            if len(tokens) < 10:
                raise ValueError
            image_id = int(tokens[0])
            qt = np.array([float(t) for t in tokens[1:8]])
            camera_id = int(tokens[8])
            name = " ".join(tokens[9:])
        except ValueError:
            raise _line_error(
                path, line_no, "expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME"
            ) from None
        if camera_id not in cameras:
            raise _line_error(path, line_no, f"camera {camera_id} is not in cameras.txt")
        # As in COLMAP's reader, the 2D points are the very next line (possibly empty).
        points_line = lines[i][1] if i < len(lines) else ""
        points_no = lines[i][0] if i < len(lines) else line_no + 1
        i += 1
        values = points_line.split()
        if len(values) % 3:
            raise _line_error(path, points_no, "expected POINTS2D[] as (X, Y, POINT3D_ID) triples")
        try:
            xy = np.array(values, dtype=np.float64).reshape(-1, 3)[:, :2]
        except ValueError:
            raise _line_error(path, points_no, "expected numbers (X, Y, POINT3D_ID)") from None
        images[image_id] = ModelImage(image_id, name, camera_id, qt[:4], qt[4:], xy.copy())
    return images


def _image_size(image_dir: Path | None, name: str, xy_centred: np.ndarray) -> tuple[int, int]:
    """Image size from the image file's header, else from the observations' extent."""
    if image_dir is not None:
        candidate = image_dir / name
        if candidate.is_file():
            try:
                from PIL import Image

                with Image.open(candidate) as image:
                    return int(image.width), int(image.height)
            except Exception:  # noqa: BLE001 - an unreadable image only loses its exact size
                pass
    if xy_centred.size == 0:
        return 2, 2
    half = np.ceil(np.abs(xy_centred).max(axis=0)) + 1
    return int(2 * half[0]), int(2 * half[1])


def _parse_numbers(path: Path, lines: list[tuple[int, str]], what: str) -> np.ndarray:
    """All whitespace-separated numbers of ``lines`` as one float64 array (vectorized).

    A token that is not a number raises :class:`InputError` naming the file and its line.
    """
    text = "\n".join(line for _, line in lines)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            values = np.fromstring(text, dtype=np.float64, sep=" ")
        except (DeprecationWarning, ValueError):
            values = None
    if values is not None:  # numpy warns (here: raises) when it cannot read to the end
        return values
    for line_no, line in lines:  # slow path, only to name the bad line
        for token in line.split():
            try:
                float(token)
            except ValueError:
                raise _line_error(
                    path, line_no, f"expected a number in {what}, got {token!r}"
                ) from None
    raise _line_error(path, lines[-1][0] if lines else 1, f"cannot parse {what}")


def _line_of_token(lines: list[tuple[int, str]], index: int) -> int:
    seen = 0
    for line_no, line in lines:
        seen += len(line.split())
        if seen > index:
            return line_no
    return (lines[-1][0] + 1) if lines else 1


def _scan_records(
    path: Path, lines: list[tuple[int, str]], values: np.ndarray, start: int, count: int, what: str
) -> tuple[np.ndarray, np.ndarray, int]:
    """Offsets and lengths of ``count`` records ``x y z r g b n (4 numbers) * n`` from ``start``.

    Records have variable length, so one pass over the counts finds them (the rest is numpy).
    """
    offsets = np.empty(count, dtype=np.int64)
    lengths = np.empty(count, dtype=np.int64)
    size = values.size
    pos = start
    counts = values  # a local name: indexing a float array in the loop
    for p in range(count):
        if pos + 7 > size:
            raise _line_error(path, _line_of_token(lines, size), f"file ends inside {what} {p}")
        n = counts[pos + 6]
        if n < 0 or n != int(n):
            raise _line_error(path, _line_of_token(lines, pos + 6), f"{what} {p}: bad count {n:g}")
        offsets[p] = pos
        lengths[p] = int(n)
        pos += 7 + 4 * int(n)
    if pos > size:
        raise _line_error(path, _line_of_token(lines, size), f"file ends inside {what} {count - 1}")
    return offsets, lengths, pos


def _gather_records(
    values: np.ndarray, offsets: np.ndarray, lengths: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, 3) xyz, (P, 3) rgb and the (O, 4) measurement rows of scanned records."""
    head = values[offsets[:, None] + np.arange(6)] if offsets.size else np.zeros((0, 6))
    starts = offsets + 7
    total = int(lengths.sum())
    first = np.repeat(starts - 4 * (np.cumsum(lengths) - lengths), lengths)
    entry = first + 4 * np.arange(total)
    rows = values[entry[:, None] + np.arange(4)] if total else np.zeros((0, 4))
    rgb = np.clip(head[:, 3:6], 0, 255).astype(np.uint8)
    return head[:, :3].copy(), rgb, rows


_BUNDLER_TO_COLMAP = np.diag([1.0, -1.0, -1.0])  # Bundler looks down -z with y up


def _find_bundle_list(path: Path) -> Path | None:
    stem = path.name[: -len(".out")]
    middle = stem[len("bundle") :] if stem.startswith("bundle") else "." + stem
    names = [f"list{middle}.txt", "list.txt", f"{stem}.list.txt"]
    for folder in (path.parent, path.parent.parent):
        for name in names:
            if (folder / name).is_file():
                return folder / name
    return None


def _read_bundler(path: Path, *, image_list: Path | None, image_dir: Path | None) -> SfmModel:
    """Bundler v0.3 ``bundle.out`` with its image list (``name [0 focal]`` per line).

    Bundler cameras look down -z with y up and keypoints centred on the image: poses become
    ``diag(1, -1, -1) [R | t]``, positions ``(x + w/2, h/2 - y)``; cameras become COLMAP's RADIAL
    (f, cx, cy, k1, k2), exactly Bundler's distortion. Images with f = 0 (not registered) and the
    points they leave unobserved are dropped.
    """
    lines = [(no, line) for no, line in _data_lines(path) if line.strip()]
    if lines and lines[0][1].lstrip().startswith("#"):
        if "v0.3" not in lines[0][1]:
            raise _line_error(
                path, lines[0][0], f"expected '# Bundle file v0.3', got {lines[0][1]!r}"
            )
        lines = lines[1:]
    values = _parse_numbers(path, lines, "the bundle file")
    if values.size < 2:
        raise _line_error(
            path, lines[0][0] if lines else 1, "expected '<num_cameras> <num_points>'"
        )
    n_cameras, n_points = int(values[0]), int(values[1])
    if n_cameras < 0 or n_points < 0 or values[0] != n_cameras or values[1] != n_points:
        raise _line_error(path, lines[0][0], "expected '<num_cameras> <num_points>'")
    list_path = image_list if image_list is not None else _find_bundle_list(path)
    names = [f"image{i:05d}.jpg" for i in range(n_cameras)]
    if list_path is not None:
        entries = [line.split() for _, line in _data_lines(Path(list_path)) if line.strip()]
        if len(entries) != n_cameras:
            raise InputError(
                f"{list_path}: lists {len(entries)} images, {path} has {n_cameras} cameras",
                field="model",
            )
        names = [parts[0] for parts in entries]
    folder = image_dir if image_dir is not None else (
        list_path.parent if list_path is not None else path.parent
    )  # fmt: skip
    camera_end = 2 + 15 * n_cameras
    if values.size < camera_end:
        raise _line_error(path, _line_of_token(lines, values.size), "file ends inside the cameras")
    raw = values[2:camera_end].reshape(n_cameras, 15)
    focal, k1, k2 = raw[:, 0], raw[:, 1], raw[:, 2]
    rotations = raw[:, 3:12].reshape(-1, 3, 3)
    translations = raw[:, 12:15]
    offsets, lengths, end = _scan_records(path, lines, values, camera_end, n_points, "point")
    if end != values.size:
        raise _line_error(path, _line_of_token(lines, end), "unexpected data after the last point")
    xyz, rgb, view = _gather_records(values, offsets, lengths)
    obs_camera = view[:, 0].astype(np.int64)
    if obs_camera.size and (obs_camera.min() < 0 or obs_camera.max() >= n_cameras):
        bad = int(np.flatnonzero((obs_camera < 0) | (obs_camera >= n_cameras))[0])
        point = int(np.searchsorted(np.cumsum(lengths), bad, side="right"))
        raise _line_error(
            path, _line_of_token(lines, int(offsets[point])),
            f"point {point} refers to a camera outside 0..{n_cameras - 1}",
        )  # fmt: skip
    obs_point = np.repeat(np.arange(n_points, dtype=np.int64), lengths)
    registered = focal > 0  # Bundler writes all-zero cameras for images it did not register
    keep = registered[obs_camera]
    obs_camera, obs_point = obs_camera[keep], obs_point[keep]
    xy_centred = view[keep, 2:4]

    cameras: dict[int, Camera] = {}
    images: dict[int, ModelImage] = {}
    order = np.argsort(obs_camera, kind="stable")
    bounds = np.searchsorted(obs_camera[order], np.arange(n_cameras + 1))
    principal = np.zeros((n_cameras, 2))
    for c in np.flatnonzero(registered).tolist():
        own = xy_centred[order[bounds[c] : bounds[c + 1]]]
        width, height = _image_size(folder, names[c], own)
        image_id = c + 1
        principal[c] = (width / 2.0, height / 2.0)
        cameras[image_id] = Camera(
            image_id, "RADIAL", width, height,
            np.array([focal[c], width / 2.0, height / 2.0, k1[c], k2[c]]),
        )  # fmt: skip
        images[image_id] = ModelImage(
            image_id, names[c], image_id,
            rotation_to_quaternion(_BUNDLER_TO_COLMAP @ rotations[c]),
            _BUNDLER_TO_COLMAP @ translations[c],
        )  # fmt: skip
    obs_xy = np.column_stack([xy_centred[:, 0] + principal[obs_camera, 0],
                              principal[obs_camera, 1] - xy_centred[:, 1]])  # fmt: skip
    return _drop_unobserved(SfmModel(
        cameras=cameras, images=images, point_ids=np.arange(n_points, dtype=np.int64),
        xyz=xyz, rgb=rgb, obs_point=obs_point, obs_image_id=obs_camera + 1,
        obs_keypoint=view[keep, 1].astype(np.int64), obs_xy=obs_xy,
    ))  # fmt: skip


def _read_nvm(path: Path, *, image_dir: Path | None) -> SfmModel:
    """VisualSFM ``NVM_V3`` file with one or several models, merged into one SfmModel.

    Each model's cameras become images with distinct ids (numbered across models in file order);
    point ids likewise. Camera lines are ``name f qw qx qy qz cx cy cz r 0`` (rotation of
    ``cam_from_world``, camera centre); points one per line, measurements relative to the image
    centre. VisualSFM's radial distortion ``r`` (undistorted = distorted (1 + r |distorted|^2))
    becomes COLMAP's SIMPLE_RADIAL ``k = -r f^2``, its first-order inverse.
    """
    all_lines = _data_lines(path)
    if not all_lines or not all_lines[0][1].strip().startswith("NVM_V3"):
        raise _line_error(path, 1, "expected the NVM_V3 header")
    header = all_lines[0][1].split()
    fixed_k = None
    if len(header) >= 6 and header[1] == "FixedK":
        try:
            fixed_k = [float(v) for v in header[2:6]]  # fx cx fy cy
        except ValueError:
            raise _line_error(path, 1, "expected FixedK fx cx fy cy") from None
    lines = [(no, line) for no, line in all_lines[1:] if line.strip()]
    folder = image_dir if image_dir is not None else path.parent

    cameras: dict[int, Camera] = {}
    images: dict[int, ModelImage] = {}
    parts: dict[str, list[np.ndarray]] = {
        k: [] for k in ("xyz", "rgb", "point", "image", "kp", "xy")
    }
    n_points_total = 0
    image_base = 0
    i = 0

    def count_at(index: int, what: str) -> int:
        if index >= len(lines):
            raise _line_error(path, (lines[-1][0] + 1) if lines else 2, f"file ends before {what}")
        line_no, line = lines[index]
        tokens = line.split()
        if len(tokens) != 1 or not tokens[0].isdigit():
            raise _line_error(path, line_no, f"expected {what}, got {line.strip()!r}")
        return int(tokens[0])

    while i < len(lines):
        n_cameras = count_at(i, "the number of cameras")
        i += 1
        if n_cameras == 0:
            break  # the end-of-models marker; what follows (PLY comments) is not a model
        if i + n_cameras > len(lines):
            raise _line_error(path, lines[-1][0], "file ends inside the cameras")
        records, names = [], []
        for line_no, line in lines[i : i + n_cameras]:
            tokens = line.split()
            try:
                if len(tokens) != 11:
                    raise ValueError
                values = [float(t) for t in tokens[1:]]
            except ValueError:
                raise _line_error(
                    path, line_no, "expected 'name f qw qx qy qz cx cy cz radial 0'"
                ) from None
            names.append(tokens[0])
            records.append(values[:9])
        i += n_cameras
        cam = np.array(records, dtype=np.float64).reshape(-1, 9)
        n_points = count_at(i, "the number of points")
        i += 1
        if i + n_points > len(lines):
            raise _line_error(path, lines[-1][0], "file ends inside the points")
        point_lines = lines[i : i + n_points]
        i += n_points
        values = _parse_numbers(path, point_lines, "the points")
        offsets, lengths, end = _scan_records(path, point_lines, values, 0, n_points, "point")
        if end != values.size:
            raise _line_error(path, _line_of_token(point_lines, end), "unexpected data in a point")
        xyz, rgb, meas = _gather_records(values, offsets, lengths)
        obs_camera = meas[:, 0].astype(np.int64)
        if obs_camera.size and (obs_camera.min() < 0 or obs_camera.max() >= n_cameras):
            bad = int(np.flatnonzero((obs_camera < 0) | (obs_camera >= n_cameras))[0])
            point = int(np.searchsorted(np.cumsum(lengths), bad, side="right"))
            raise _line_error(
                path, point_lines[point][0],
                f"point {point} refers to a camera outside 0..{n_cameras - 1}",
            )  # fmt: skip
        order = np.argsort(obs_camera, kind="stable")
        bounds = np.searchsorted(obs_camera[order], np.arange(n_cameras + 1))
        principal = np.empty((n_cameras, 2))
        for c in range(n_cameras):
            image_id = image_base + c + 1
            focal, qvec, centre, radial = cam[c, 0], cam[c, 1:5], cam[c, 5:8], cam[c, 8]
            own = meas[order[bounds[c] : bounds[c + 1]], 2:4]
            width, height = _image_size(folder, names[c], own)
            if fixed_k is not None:
                cx, cy = fixed_k[1], fixed_k[3]
                params = np.array([fixed_k[0], fixed_k[2], cx, cy])
                cameras[image_id] = Camera(image_id, "PINHOLE", width, height, params)
            else:
                cx, cy = width / 2.0, height / 2.0
                params = np.array([focal, cx, cy, -radial * focal**2])
                cameras[image_id] = Camera(image_id, "SIMPLE_RADIAL", width, height, params)
            principal[c] = (cx, cy)
            qvec = qvec / np.linalg.norm(qvec)
            tvec = -quaternion_to_rotation(qvec) @ centre
            images[image_id] = ModelImage(image_id, names[c], image_id, qvec, tvec)
        parts["xyz"].append(xyz)
        parts["rgb"].append(rgb)
        parts["point"].append(
            np.repeat(np.arange(n_points, dtype=np.int64), lengths) + n_points_total
        )
        parts["image"].append(obs_camera + image_base + 1)
        parts["kp"].append(meas[:, 1].astype(np.int64))
        parts["xy"].append(meas[:, 2:4] + principal[obs_camera])
        n_points_total += n_points
        image_base += n_cameras
    if not images:
        raise _line_error(path, lines[0][0] if lines else 1, "no model in the file")
    return _drop_unobserved(SfmModel(
        cameras=cameras, images=images,
        point_ids=np.arange(n_points_total, dtype=np.int64),
        xyz=np.concatenate(parts["xyz"]), rgb=np.concatenate(parts["rgb"]),
        obs_point=np.concatenate(parts["point"]), obs_image_id=np.concatenate(parts["image"]),
        obs_keypoint=np.concatenate(parts["kp"]), obs_xy=np.concatenate(parts["xy"]),
    ))  # fmt: skip


def _drop_unobserved(model: SfmModel) -> SfmModel:
    """Keep points that still have an observation (Bundler points seen only by dropped cameras)."""
    seen = np.bincount(model.obs_point, minlength=model.num_points) > 0
    if seen.all():
        return model
    return _take_points(model, np.flatnonzero(seen))


# ---------------------------------------------------------------------------------------------
# Writing


def write_colmap_model(model: SfmModel, directory: Path) -> None:
    """Write ``model`` as a COLMAP binary model (cameras.bin, images.bin, points3D.bin).

    Written into a temporary sibling folder and renamed into place, so ``directory`` holds
    either the complete previous content or the complete new model. Images with known
    ``keypoints`` keep them all (observations keep their keypoint indices, matching the
    features database they came from); otherwise each image's 2D points are its observations.
    """
    directory = Path(directory)
    parent = directory.parent
    parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{directory.name}.tmp-", dir=parent))
    try:
        obs_keypoint = _write_images_binary(model, work / "images.bin")
        _write_cameras_binary(model, work / "cameras.bin")
        _write_points_binary(model, obs_keypoint, work / "points3D.bin")
        for name in ("cameras.bin", "images.bin", "points3D.bin"):
            with open(work / name, "rb") as handle:
                os.fsync(handle.fileno())
        if directory.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{directory.name}.old-", dir=parent))
            os.replace(directory, old / "model")
            os.replace(work, directory)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(work, directory)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise


def _write_cameras_binary(model: SfmModel, path: Path) -> None:
    parts = [struct.pack("<Q", len(model.cameras))]
    for camera_id in sorted(model.cameras):
        camera = model.cameras[camera_id]
        if camera.model not in CAMERA_MODEL_IDS:
            raise InputError(f"camera {camera_id}: unknown COLMAP model {camera.model!r}")
        model_id, n_params = CAMERA_MODEL_IDS[camera.model]
        params = np.asarray(camera.params, dtype="<f8")
        if params.size != n_params:
            raise InputError(f"camera {camera_id}: {camera.model} needs {n_params} parameters")
        parts.append(struct.pack("<iiQQ", camera_id, model_id, camera.width, camera.height))
        parts.append(params.tobytes())
    path.write_bytes(b"".join(parts))


def _write_images_binary(model: SfmModel, path: Path) -> np.ndarray:
    """Write images.bin; return the keypoint index of each observation in the written file."""
    image_ids = model.image_ids()
    order = np.lexsort((model.obs_keypoint, model.obs_image_id))
    sorted_image = model.obs_image_id[order]
    bounds = np.searchsorted(sorted_image, np.concatenate([image_ids, [np.iinfo(np.int64).max]]))
    written_kp = np.empty(model.num_observations, dtype=np.int64)
    point_ids = np.asarray(model.point_ids, dtype=np.int64)
    with open(path, "wb") as handle:
        handle.write(struct.pack("<Q", image_ids.size))
        for row, image_id in enumerate(image_ids.tolist()):
            image = model.images[image_id]
            rows = order[bounds[row] : bounds[row + 1]]
            kp = model.obs_keypoint[rows]
            if image.keypoints is not None and (kp.size == 0 or kp.min() >= 0):
                xy = np.asarray(image.keypoints, dtype=np.float64).reshape(-1, 2)
                if kp.size and kp.max() >= xy.shape[0]:
                    raise InputError(f"image {image.name!r}: observation keypoint out of range")
                if kp.size and np.any(np.diff(kp) == 0):
                    raise InputError(f"image {image.name!r}: two points share one keypoint")
                written_kp[rows] = kp
            else:
                xy = model.obs_xy[rows]
                written_kp[rows] = np.arange(rows.size)
                kp = written_kp[rows]
            points = np.zeros(xy.shape[0], dtype=_POINT2D_DTYPE)
            points["x"], points["y"] = xy[:, 0], xy[:, 1]
            points["point3D_id"] = _INVALID_POINT3D
            points["point3D_id"][kp] = point_ids[model.obs_point[rows]].astype(np.uint64)
            qt = np.concatenate([image.qvec, image.tvec]).astype(np.float64)
            handle.write(struct.pack("<I7dI", image_id, *qt.tolist(), image.camera_id))
            handle.write(image.name.encode("utf-8") + b"\0")
            handle.write(struct.pack("<Q", xy.shape[0]))
            handle.write(points.tobytes())
    return written_kp


def _write_points_binary(model: SfmModel, obs_keypoint: np.ndarray, path: Path) -> None:
    count = model.num_points
    lengths = model.track_lengths()
    headers = np.zeros(count, dtype=_POINT_HEADER_DTYPE)
    headers["id"] = model.point_ids
    headers["xyz"] = model.xyz
    headers["rgb"] = model.rgb
    headers["error"] = model.point_errors if model.point_errors is not None else -1.0
    headers["n"] = lengths
    track = np.empty(model.num_observations, dtype=_TRACK_DTYPE)
    track["image_id"] = model.obs_image_id
    track["point2D_idx"] = obs_keypoint
    header_size = _POINT_HEADER_DTYPE.itemsize
    first_obs = np.concatenate([[0], np.cumsum(lengths)])
    offsets = 8 + header_size * np.arange(count, dtype=np.int64) + 8 * first_obs[:-1]
    out = np.empty(8 + header_size * count + 8 * model.num_observations, dtype=np.uint8)
    out[:8] = np.frombuffer(struct.pack("<Q", count), dtype=np.uint8)
    header_bytes = headers.view(np.uint8).reshape(count, header_size)
    columns = np.arange(header_size)
    for start in range(0, count, 200_000):
        stop = min(start + 200_000, count)
        out[offsets[start:stop, None] + columns] = header_bytes[start:stop]
    track_bytes = track.view(np.uint8).reshape(-1, 8)
    rank = np.arange(model.num_observations) - np.repeat(first_obs[:-1], lengths)
    columns = np.arange(8)
    for start in range(0, model.num_observations, 1_000_000):
        stop = min(start + 1_000_000, model.num_observations)
        first = offsets[model.obs_point[start:stop]] + header_size + 8 * rank[start:stop]
        out[first[:, None] + columns] = track_bytes[start:stop]
    path.write_bytes(out.tobytes())


# ---------------------------------------------------------------------------------------------
# Sub-models


def submodel(model: SfmModel, keep_image_ids: Iterable[int]) -> SfmModel:
    """The model seen by the selected images only (Havlena et al., Sec. 3.4).

    Drops the other images and their observations, then the points left with fewer than two
    observations (no longer triangulated), and the cameras no kept image uses. Raises
    :class:`InputError` for image ids the model does not have.
    """
    keep = np.unique(np.asarray(list(keep_image_ids), dtype=np.int64))
    image_ids = model.image_ids()
    unknown = np.setdiff1d(keep, image_ids)
    if unknown.size:
        raise InputError(
            f"{unknown.size} image id(s) not in the model, e.g. {int(unknown[0])}",
            field="keep_images",
        )
    obs_keep = np.isin(model.obs_image_id, keep)
    remaining = np.bincount(model.obs_point[obs_keep], minlength=model.num_points)
    points = np.flatnonzero(remaining >= 2)
    reduced = _take_points(model, points, obs_mask=obs_keep)
    images = {i: model.images[i] for i in keep.tolist()}
    cameras = {c: model.cameras[c] for c in sorted({im.camera_id for im in images.values()})}
    return replace(reduced, images=images, cameras=cameras)


def select_points(model: SfmModel, keep_point_ids: Iterable[int]) -> SfmModel:
    """The model with only the given points (by id) and all their observations."""
    wanted = np.unique(np.asarray(list(keep_point_ids), dtype=np.int64))
    order = np.argsort(model.point_ids, kind="stable")
    pos = np.searchsorted(model.point_ids[order], wanted)
    pos_clipped = np.minimum(pos, max(model.num_points - 1, 0))
    found = (model.num_points > 0) & (model.point_ids[order][pos_clipped] == wanted)
    if not np.all(found):
        missing = wanted[~found]
        raise InputError(
            f"{missing.size} point id(s) not in the model, e.g. {int(missing[0])}",
            field="keep_point_ids",
        )
    return _take_points(model, np.sort(order[pos_clipped]))


def _take_points(
    model: SfmModel, points: np.ndarray, *, obs_mask: np.ndarray | None = None
) -> SfmModel:
    """Points ``points`` (sorted indices) with their observations (within ``obs_mask``)."""
    remap = np.full(model.num_points, -1, dtype=np.int64)
    remap[points] = np.arange(points.size)
    keep = remap[model.obs_point] >= 0
    if obs_mask is not None:
        keep &= obs_mask
    return replace(
        model,
        point_ids=model.point_ids[points],
        xyz=model.xyz[points],
        rgb=model.rgb[points],
        obs_point=remap[model.obs_point[keep]],
        obs_image_id=model.obs_image_id[keep],
        obs_keypoint=model.obs_keypoint[keep],
        obs_xy=model.obs_xy[keep],
        descriptors=model.descriptors[keep] if model.descriptors is not None else None,
        point_errors=model.point_errors[points] if model.point_errors is not None else None,
    )


# ---------------------------------------------------------------------------------------------
# Rotations


def quaternion_to_rotation(qvec: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of a unit quaternion ``(w, x, y, z)`` (COLMAP's convention)."""
    w, x, y, z = np.asarray(qvec, dtype=np.float64) / np.linalg.norm(qvec)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def rotation_to_quaternion(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` with ``w >= 0`` of a (3, 3) rotation matrix."""
    m = np.asarray(rotation, dtype=np.float64)
    # The eigenvector of the symmetric 4x4 matrix of Bar-Itzhack: robust for any rotation.
    k = np.array([
        [m[0, 0] - m[1, 1] - m[2, 2], m[1, 0] + m[0, 1], m[2, 0] + m[0, 2], m[2, 1] - m[1, 2]],
        [m[1, 0] + m[0, 1], m[1, 1] - m[0, 0] - m[2, 2], m[2, 1] + m[1, 2], m[0, 2] - m[2, 0]],
        [m[2, 0] + m[0, 2], m[2, 1] + m[1, 2], m[2, 2] - m[0, 0] - m[1, 1], m[1, 0] - m[0, 1]],
        [m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1], m[0, 0] + m[1, 1] + m[2, 2]],
    ]) / 3.0  # fmt: skip
    values, vectors = np.linalg.eigh(k)
    x, y, z, w = vectors[:, np.argmax(values)]
    q = np.array([w, x, y, z])
    return q if w >= 0 else -q
