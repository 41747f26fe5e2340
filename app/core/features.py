"""Image decoding and SIFT features: the one decoding path for the CLI, the workers and the API.

Descriptors are stored the way COLMAP stores them in ``database.db`` (RootSIFT, Arandjelovic &
Zisserman 2012: L1-normalize, square root, times 512, clipped to uint8), so the keypoints and
descriptors of a COLMAP model's ``database.db`` and those OpenCV extracts from a query are
directly comparable (measured on lund_door: the same keypoint detected by both has a RootSIFT
cosine similarity of 0.996 in the median). Keypoint coordinates follow COLMAP's convention too:
original (full resolution) image pixels, with the centre of the top-left pixel at (0.5, 0.5).
"""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from PIL import Image, ImageFile, UnidentifiedImageError

from app.core.errors import InputError

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp", ".webp")
# COLMAP's uint8 descriptor scale (FeatureDescriptorsToUnsignedByte): 512 * RootSIFT, clipped.
DESCRIPTOR_SCALE = 512.0


@dataclass
class ImageFeatures:
    """SIFT features of one image.

    ``keypoints`` (N, 2) float32 in original image pixels (COLMAP convention, see module doc);
    ``descriptors`` (N, 128) uint8 RootSIFT x 512; ``width``/``height`` of the original image;
    ``focal_px`` the focal length in pixels from EXIF, or None when unknown.
    """

    keypoints: np.ndarray
    descriptors: np.ndarray
    width: int
    height: int
    focal_px: float | None = None

    def __len__(self) -> int:
        return int(self.keypoints.shape[0])


@dataclass
class DecodedImage:
    """A grayscale image (H, W) uint8, possibly reduced while decoding, with the original size."""

    gray: np.ndarray
    width: int
    height: int
    focal_px: float | None


def list_images(folder: Path) -> list[Path]:
    """Image files of ``folder`` (by suffix, sorted by name); InputError when there are none."""
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder of images", field=str(folder))
    images = sorted(
        p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES
    )
    if not images:
        raise InputError(
            f"no images in {folder} (accepted: {', '.join(IMAGE_SUFFIXES)})",
            field=str(folder),
            code="no_images",
        )
    return images


def _read_bytes(data: bytes | Path, name: str) -> bytes:
    if isinstance(data, bytes | bytearray | memoryview):
        return bytes(data)
    try:
        return Path(data).read_bytes()
    except OSError as error:
        raise InputError(f"cannot read image {name}: {error.strerror}", field=name) from error


def exif_focal_px(image: Image.Image, width: int, height: int) -> float | None:
    """Focal length in pixels from EXIF, or None.

    Rule: ``FocalLengthIn35mmFilm`` (f35) gives f = f35 / 36 mm * max(width, height) (the 35 mm
    frame is 36 mm wide along its long side). Otherwise ``FocalLength`` (mm) with
    ``FocalPlaneXResolution`` and its unit gives f = FocalLength * pixels-per-mm (only when the
    result is plausible, 0.1-20 x the long side: the tag refers to the sensor's pixel grid, which
    a resized file no longer has). Anything else: unknown, and the pose solver estimates the
    focal length.
    """
    try:
        exif = image.getexif()
        sub = exif.get_ifd(0x8769)  # Exif IFD holds the focal tags
    except Exception:  # noqa: BLE001 - a broken EXIF block is just "no focal"
        return None
    tags = {**dict(exif), **dict(sub)}
    f35 = tags.get(0xA405)
    if f35:
        try:
            f35 = float(f35)
        except (TypeError, ValueError):
            f35 = 0.0
        if f35 > 0:
            return f35 / 36.0 * max(width, height)
    focal_mm = tags.get(0x920A)
    x_res = tags.get(0xA20E)
    unit = tags.get(0xA210)
    try:
        focal_mm = float(focal_mm) if focal_mm else 0.0
        x_res = float(x_res) if x_res else 0.0
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    mm_per_unit = {2: 25.4, 3: 10.0, 4: 1.0}.get(int(unit) if unit else 2)
    if focal_mm > 0 and x_res > 0 and mm_per_unit:
        focal = focal_mm * x_res / mm_per_unit
        if 0.1 * max(width, height) < focal < 20 * max(width, height):
            return focal
    return None


def decode_gray(
    data: bytes | Path, *, max_pixels: int, name: str, reduce_to: int | None = None
) -> DecodedImage:
    """Decode to grayscale, checking the pixel count from the header before decoding.

    ``reduce_to``: when given, JPEG decoding may use DCT scaling (Pillow's ``draft``) to a size
    whose long side is still at least ``reduce_to`` (fast, and the subsequent area resize to the
    working size is unaffected). Raises InputError naming ``name`` for unreadable, truncated or
    over-limit images (a decompression bomb is refused before any pixel is decoded).
    """
    raw = _read_bytes(data, name)
    ImageFile.LOAD_TRUNCATED_IMAGES = False
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)
        try:
            image = Image.open(io.BytesIO(raw))
        except Image.DecompressionBombError as error:
            raise InputError(
                f"image {name} has too many pixels: {error}", field=name, code="image_too_large"
            ) from error
        except (UnidentifiedImageError, OSError, ValueError) as error:
            raise InputError(
                f"cannot decode image {name}: not a readable image file",
                field=name,
                code="unreadable_image",
            ) from error
        width, height = image.size
        if width * height > max_pixels:
            raise InputError(
                f"image {name} is {width}x{height} = {width * height} pixels, over the limit of "
                f"{max_pixels} pixels",
                field=name,
                code="image_too_large",
            )
        focal = exif_focal_px(image, width, height)
        try:
            if reduce_to is not None and image.format == "JPEG":
                scale = reduce_to / max(width, height)
                if scale < 1.0:
                    image.draft("L", (int(np.ceil(width * scale)), int(np.ceil(height * scale))))
            gray = np.asarray(image.convert("L"))
        except (OSError, ValueError, SyntaxError, Image.DecompressionBombError) as error:
            raise InputError(
                f"cannot decode image {name}: truncated or corrupt ({error})",
                field=name,
                code="unreadable_image",
            ) from error
    if gray.ndim != 2 or gray.size == 0:
        raise InputError(f"cannot decode image {name}: empty image", field=name)
    return DecodedImage(np.ascontiguousarray(gray), width, height, focal)


def decode_image(data: bytes | Path, *, max_pixels: int, name: str) -> np.ndarray:
    """Full-resolution grayscale image (H, W) uint8; InputError for unreadable / truncated /
    over-limit images (see :func:`decode_gray`)."""
    return decode_gray(data, max_pixels=max_pixels, name=name).gray


def rootsift_uint8(descriptors: np.ndarray) -> np.ndarray:
    """OpenCV SIFT descriptors (N, 128) float -> RootSIFT x 512 clipped to uint8 (COLMAP's)."""
    d = np.asarray(descriptors, dtype=np.float32)
    d = d / np.maximum(d.sum(axis=1, keepdims=True), 1e-12)
    return np.clip(np.round(np.sqrt(d) * DESCRIPTOR_SCALE), 0, 255).astype(np.uint8)


def descriptors_unit(descriptors: np.ndarray) -> np.ndarray:
    """uint8 RootSIFT descriptors (N, 128) -> float32 L2-unit vectors (for k-means/matching)."""
    d = np.asarray(descriptors, dtype=np.float32)
    return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)


#: The contrast threshold of a second SIFT pass on a query with too few features.
LOW_CONTRAST_THRESHOLD = 0.02


def extract_sift(
    gray: np.ndarray,
    *,
    width: int,
    height: int,
    max_size: int,
    max_features: int,
    focal_px: float | None = None,
    min_features: int = 0,
) -> ImageFeatures:
    """SIFT on ``gray`` resized so its long side is at most ``max_size``.

    ``gray`` may already be reduced (``decode_gray(reduce_to=...)``); ``width``/``height`` are the
    original size, in whose pixels keypoints are returned. At most ``max_features`` keypoints, the
    strongest by detector response. With fewer than ``min_features`` at OpenCV's contrast
    threshold (0.04), SIFT runs again at :data:`LOW_CONTRAST_THRESHOLD` (queries only: a
    320-px tourist photo has ~300 features at 0.04 and ~700 at 0.02, and a reduced database
    needs every one).
    """
    h, w = gray.shape
    scale = min(1.0, max_size / max(width, height))
    target = (max(1, round(width * scale)), max(1, round(height * scale)))
    if (w, h) != target:
        gray = cv2.resize(gray, target, interpolation=cv2.INTER_AREA)
    sift = cv2.SIFT_create(nfeatures=max_features)
    keypoints, descriptors = sift.detectAndCompute(gray, None)
    if len(keypoints) < min_features:
        low = cv2.SIFT_create(nfeatures=max_features, contrastThreshold=LOW_CONTRAST_THRESHOLD)
        keypoints, descriptors = low.detectAndCompute(gray, None)
    if descriptors is None or not keypoints:
        return ImageFeatures(
            np.zeros((0, 2), np.float32), np.zeros((0, 128), np.uint8), width, height, focal_px
        )
    if len(keypoints) > max_features:  # extra orientations of the same point can exceed the cap
        order = np.argsort([-kp.response for kp in keypoints], kind="stable")[:max_features]
        keypoints = [keypoints[i] for i in order]
        descriptors = descriptors[order]
    xy = np.array([kp.pt for kp in keypoints], dtype=np.float64)
    # OpenCV pixel centres are integers; COLMAP's are at +0.5. Map through continuous coordinates.
    sx = width / target[0]
    sy = height / target[1]
    xy = np.column_stack([(xy[:, 0] + 0.5) * sx, (xy[:, 1] + 0.5) * sy]).astype(np.float32)
    return ImageFeatures(xy, rootsift_uint8(descriptors), width, height, focal_px)


def image_features(
    data: bytes | Path,
    *,
    name: str,
    max_size: int,
    max_features: int,
    max_pixels: int,
    min_features: int = 0,
) -> ImageFeatures:
    """Decode (with the pixel limit) and extract SIFT: what both index and localize run
    (``min_features``: see :func:`extract_sift`)."""
    decoded = decode_gray(data, max_pixels=max_pixels, name=name, reduce_to=max_size)
    return extract_sift(
        decoded.gray,
        width=decoded.width,
        height=decoded.height,
        max_size=max_size,
        max_features=max_features,
        focal_px=decoded.focal_px,
        min_features=min_features,
    )
