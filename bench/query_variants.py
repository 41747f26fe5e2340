"""Tourist-style variants of a photo, generated in code: how held-out tourist photos differ.

Each variant is one of the ways tourist photos of a landmark differ from the database's (issue
11): a crop or zoom to 30-60 % of the frame's area at a random position, a small photo (long
side 320-640 px), a tilt of 5-15 degrees either way (cropped to the largest upright rectangle of
the same aspect ratio, as a straightened photo is), JPEG quality 40, an exposure change (gain
0.5-1.6 and gamma 0.7-1.4), and all of them at once. The variants carry no EXIF (a processed
photo often has none), so the pose must estimate the focal length. Deterministic per seed.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

VARIANT_KINDS = ("crop", "small", "tilt", "jpeg40", "exposure", "combined")


def _decode(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"cannot decode {path}")
    return image


def _encode(image: np.ndarray, quality: int = 92) -> bytes:
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return data.tobytes()


def crop(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A window of 30-60 % of the frame's area, same aspect ratio, at a random position."""
    height, width = image.shape[:2]
    side = math.sqrt(rng.uniform(0.3, 0.6))
    w, h = int(round(width * side)), int(round(height * side))
    x0 = int(rng.integers(0, width - w + 1))
    y0 = int(rng.integers(0, height - h + 1))
    return image[y0 : y0 + h, x0 : x0 + w]


def small(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Downscaled to a long side of 320-640 px."""
    height, width = image.shape[:2]
    scale = float(rng.uniform(320, 640)) / max(width, height)
    size = (max(1, round(width * scale)), max(1, round(height * scale)))
    return cv2.resize(image, size, interpolation=cv2.INTER_AREA)


def tilt(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Rotated by 5-15 degrees either way about the centre, cropped to the largest centred
    upright rectangle of the frame's aspect ratio that holds no border."""
    height, width = image.shape[:2]
    angle = float(rng.uniform(5, 15)) * (1 if rng.random() < 0.5 else -1)
    rotation = cv2.getRotationMatrix2D((width / 2, height / 2), angle, 1.0)
    rotated = cv2.warpAffine(image, rotation, (width, height), flags=cv2.INTER_LINEAR)
    a = math.radians(abs(angle))
    # A centred w' x h' rectangle (w'/h' = w/h) fits inside the rotated frame when its corners'
    # projections on the frame's axes stay within the half sizes.
    shrink = min(
        width / (width * math.cos(a) + height * math.sin(a)),
        height / (width * math.sin(a) + height * math.cos(a)),
    )
    w, h = int(width * shrink), int(height * shrink)
    x0, y0 = (width - w) // 2, (height - h) // 2
    return rotated[y0 : y0 + h, x0 : x0 + w]


def exposure(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Gain 0.5-1.6 and gamma 0.7-1.4 on [0, 1] intensities."""
    gain, gamma = float(rng.uniform(0.5, 1.6)), float(rng.uniform(0.7, 1.4))
    scaled = np.clip(gain * (image.astype(np.float32) / 255.0) ** gamma, 0.0, 1.0)
    return (scaled * 255.0 + 0.5).astype(np.uint8)


def make_variant(path: Path, kind: str, seed: int) -> bytes:
    """The ``kind`` variant (one of :data:`VARIANT_KINDS`) of the photo at ``path``, as JPEG."""
    rng = np.random.default_rng(seed)
    image = _decode(path)
    if kind == "crop":
        return _encode(crop(image, rng))
    if kind == "small":
        return _encode(small(image, rng))
    if kind == "tilt":
        return _encode(tilt(image, rng))
    if kind == "jpeg40":
        return _encode(image, quality=40)
    if kind == "exposure":
        return _encode(exposure(image, rng))
    if kind == "combined":
        return _encode(small(exposure(tilt(crop(image, rng), rng), rng), rng), quality=40)
    raise ValueError(f"unknown variant kind {kind!r}; known: {', '.join(VARIANT_KINDS)}")
