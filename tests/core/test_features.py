"""Decoding (bad input, pixel limit), SIFT conventions, EXIF focal, COLMAP compatibility."""

from __future__ import annotations

import io
import struct
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
from PIL import Image

from app.core.errors import InputError
from app.core.features import (
    decode_gray,
    decode_image,
    descriptors_unit,
    extract_sift,
    image_features,
    list_images,
    rootsift_uint8,
)
from tests.synthetic_scenes import texture


def _jpeg(image: np.ndarray, **kwargs) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="JPEG", quality=92, **kwargs)
    return buffer.getvalue()


def _png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header claims width x height (no pixel data: a decompression-bomb probe)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + kind
            + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        )

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 8))


def test_decode_round_trip_and_pixel_limit():
    image = texture(1, 256)
    data = _jpeg(image)
    gray = decode_image(data, max_pixels=10**6, name="t.jpg")
    assert gray.shape == (256, 256) and gray.dtype == np.uint8
    assert np.abs(gray.astype(int) - image).mean() < 4
    with pytest.raises(InputError, match="t.jpg is 256x256 = 65536 pixels, over the limit"):
        decode_image(data, max_pixels=65535, name="t.jpg")


def test_decompression_bomb_is_refused_from_the_header():
    bomb = _png_header_only(200_000, 200_000)  # 4e10 pixels claimed, 60 bytes on disk
    with pytest.raises(InputError) as error:
        decode_image(bomb, max_pixels=50_000_000, name="bomb.png")
    assert error.value.code == "image_too_large" and "bomb.png" in str(error.value)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda data: data[: len(data) // 2], "truncated or corrupt"),
        (lambda data: b"not an image at all", "not a readable image"),
        (lambda data: b"", "not a readable image"),
    ],
)
def test_unreadable_images_name_the_file(make, message):
    data = make(_jpeg(texture(2, 300)))
    with pytest.raises(InputError, match=message) as error:
        decode_image(data, max_pixels=10**7, name="photos/broken.jpg")
    assert "photos/broken.jpg" in str(error.value)


def test_missing_file_and_empty_folder(tmp_path: Path):
    with pytest.raises(InputError, match="cannot read image"):
        decode_image(tmp_path / "missing.jpg", max_pixels=10, name="missing.jpg")
    (tmp_path / "notes.txt").write_text("no images here")
    with pytest.raises(InputError, match="no images in") as error:
        list_images(tmp_path)
    assert error.value.code == "no_images"
    (tmp_path / "b.PNG").write_bytes(b"x")
    (tmp_path / "a.jpg").write_bytes(b"x")
    assert [p.name for p in list_images(tmp_path)] == ["a.jpg", "b.PNG"]


def test_sift_keypoints_in_original_pixels_colmap_convention():
    image = cv2.resize(texture(3, 600), (1200, 900))
    features = extract_sift(image, width=1200, height=900, max_size=600, max_features=800)
    assert len(features) == 800 and features.descriptors.dtype == np.uint8
    # Independent: OpenCV on the resized image, centres moved to +0.5, scaled by 2.
    small = cv2.resize(image, (600, 450), interpolation=cv2.INTER_AREA)
    kps, des = cv2.SIFT_create(nfeatures=800).detectAndCompute(small, None)
    expected = (np.array([k.pt for k in kps]) + 0.5) * 2.0
    got = features.keypoints.astype(np.float64)
    nearest = np.min(np.linalg.norm(got[:, None] - expected[None], axis=2), axis=1)
    assert np.median(nearest) < 1e-3
    # RootSIFT: unit(uint8) ~ sqrt(L1-normalized OpenCV descriptor).
    root = np.sqrt(des / des.sum(axis=1, keepdims=True))
    np.testing.assert_allclose(descriptors_unit(rootsift_uint8(des)), root, atol=0.01)


def test_exif_focal_from_35mm_equivalent():
    image = texture(4, 400)
    exif = Image.Exif()
    exif.get_ifd(0x8769)[0xA405] = 28  # 28 mm equivalent
    decoded = decode_gray(_jpeg(image, exif=exif), max_pixels=10**6, name="e.jpg")
    assert decoded.focal_px == pytest.approx(28 / 36 * 400)
    assert decode_gray(_jpeg(image), max_pixels=10**6, name="e.jpg").focal_px is None


def test_draft_decoding_keeps_original_coordinates():
    image = cv2.resize(texture(5, 512), (2048, 1536))
    data = _jpeg(image)
    fast = image_features(data, name="big.jpg", max_size=512, max_features=500, max_pixels=10**8)
    full = extract_sift(image, width=2048, height=1536, max_size=512, max_features=500)
    assert (fast.width, fast.height) == (2048, 1536)
    # Same features up to JPEG/DCT-scaling noise: most keypoints coincide within 2 px.
    d = np.min(np.linalg.norm(fast.keypoints[:, None] - full.keypoints[None], axis=2), axis=1)
    assert np.mean(d < 2.0) > 0.7


def test_opencv_rootsift_matches_colmap_database_descriptors(shared_datasets, test_cache):
    """The database.db descriptors pycolmap wrote and our OpenCV RootSIFT are one space."""
    import pycolmap
    from scipy.spatial import cKDTree

    from tests.sfm_cache import colmap_model, dataset_images

    names = [
        n
        for n in dataset_images(shared_datasets, "lund_door")
        if n not in ("DSC_0006.JPG", "DSC_0009.JPG")
    ]
    folder = colmap_model(shared_datasets, test_cache, "lund_door", image_names=names)
    database = pycolmap.Database.open(str(folder / "database.db"))
    try:
        record = database.read_image_with_name("DSC_0003.JPG")
        colmap_xy = np.asarray(database.read_keypoints(record.image_id))[:, :2]
        colmap_desc = np.asarray(database.read_descriptors(record.image_id).data)
    finally:
        database.close()
    ours = image_features(
        shared_datasets / "lund_door" / "images" / "DSC_0003.JPG",
        name="DSC_0003.JPG",
        max_size=1024,
        max_features=4096,
        max_pixels=10**8,
    )
    distance, nearest = cKDTree(colmap_xy).query(ours.keypoints)
    close = distance < 1.0
    assert close.sum() > 1000  # the same keypoints, in the same pixel convention
    cosine = (
        descriptors_unit(ours.descriptors[close]) * descriptors_unit(colmap_desc[nearest[close]])
    ).sum(axis=1)
    assert np.median(cosine) > 0.98


def test_a_query_with_few_features_is_extracted_again_at_a_lower_contrast(shared_datasets):
    """Regression (issue 11): a 334-px tourist photo had 334 SIFT features at OpenCV's default
    contrast, too few to pose against a reduced database; queries get a second, lower pass."""
    from app.core.features import LOW_CONTRAST_THRESHOLD

    photo = cv2.imread(str(shared_datasets / "strecha_fountain_P11" / "images" / "0002.jpg"), 0)
    small = cv2.resize(photo, (334, 223), interpolation=cv2.INTER_AREA)
    plain = extract_sift(small, width=334, height=223, max_size=1024, max_features=4096)
    again = extract_sift(
        small, width=334, height=223, max_size=1024, max_features=4096, min_features=1000
    )
    default_count = len(cv2.SIFT_create(nfeatures=4096).detect(small, None))
    low_count = len(
        cv2.SIFT_create(nfeatures=4096, contrastThreshold=LOW_CONTRAST_THRESHOLD).detect(
            small, None
        )
    )
    assert len(plain) == default_count < 1000
    assert len(again) == low_count > 2 * len(plain)
    # Enough features already: one pass, the same features.
    large = cv2.resize(photo, (1024, 683), interpolation=cv2.INTER_AREA)
    first = extract_sift(large, width=1024, height=683, max_size=1024, max_features=4096)
    assert len(first) >= 1000
    kept = extract_sift(
        large, width=1024, height=683, max_size=1024, max_features=4096, min_features=1000
    )
    np.testing.assert_array_equal(kept.keypoints, first.keypoints)
