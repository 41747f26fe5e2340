"""pycolmap SfM models of the shared photo sets, built once and cached for the whole suite.

``colmap_model`` runs COLMAP's standard pipeline (SIFT extraction, exhaustive matching,
incremental mapping) through pycolmap on a shared set (or a subset of its images) and caches the
result under ``test_cache`` by a key of its inputs. The returned folder holds the COLMAP binary
model directly (``cameras.bin``, ``images.bin``, ``points3D.bin``, so ``read_model(folder)``
works) and the ``database.db`` with the keypoints and descriptors the model was built from.

Builds are atomic (a temporary folder renamed into place) and serialized by a lock file, so an
interrupted run never leaves a half cache and two test processes never build the same model twice.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp")
# Bump when the build recipe changes so stale caches are not reused.
_RECIPE_VERSION = 1


def dataset_images(shared_datasets: Path, set_name: str) -> list[str]:
    """Sorted image file names of a shared set (``<set>/images``), non-images excluded."""
    folder = shared_datasets / set_name / "images"
    return sorted(p.name for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)


def colmap_model(
    shared_datasets: Path,
    test_cache: Path,
    set_name: str,
    *,
    image_names: Sequence[str] | None = None,
    max_image_size: int = 1024,
    max_features: int = 4096,
) -> Path:
    """Folder with the COLMAP binary model of ``set_name`` and its ``database.db`` (cached).

    ``image_names`` restricts the reconstruction to those files of ``<set>/images`` (all images
    when None). Only the largest reconstruction is kept. Raises ``RuntimeError`` when pycolmap
    registers nothing.
    """
    import pycolmap

    image_dir = shared_datasets / set_name / "images"
    names = (
        sorted(image_names)
        if image_names is not None
        else dataset_images(shared_datasets, set_name)
    )
    key_source = {
        "recipe": _RECIPE_VERSION,
        "pycolmap": pycolmap.__version__,
        "set": set_name,
        "images": names,
        "sizes": [(image_dir / n).stat().st_size for n in names],
        "max_image_size": max_image_size,
        "max_features": max_features,
    }
    key = hashlib.sha256(json.dumps(key_source, sort_keys=True).encode()).hexdigest()[:16]
    root = test_cache / "sfm"
    root.mkdir(parents=True, exist_ok=True)
    target = root / f"{set_name}-{key}"
    if (target / "points3D.bin").is_file():
        return target

    with open(root / f"{set_name}-{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if (target / "points3D.bin").is_file():
            return target
        work = Path(tempfile.mkdtemp(prefix=f".{set_name}-{key}-", dir=root))
        try:
            _build(pycolmap, image_dir, names, work, max_image_size, max_features)
            (work / "cache_key.json").write_text(json.dumps(key_source, indent=1))
            if target.exists():
                shutil.rmtree(target)
            os.replace(work, target)
        finally:
            if work.exists():
                shutil.rmtree(work, ignore_errors=True)
    return target


def _build(
    pycolmap, image_dir: Path, names: list[str], work: Path, max_image_size: int, max_features: int
) -> None:
    pycolmap.set_random_seed(0)
    database_path = work / "database.db"
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.max_image_size = max_image_size
    extraction.sift.max_num_features = max_features
    extraction.num_threads = 2
    pycolmap.extract_features(
        database_path,
        image_dir,
        image_names=names,
        camera_mode=pycolmap.CameraMode.AUTO,
        extraction_options=extraction,
        device=pycolmap.Device.cpu,
    )
    matching = pycolmap.FeatureMatchingOptions()
    matching.num_threads = 2
    pycolmap.match_exhaustive(database_path, matching_options=matching, device=pycolmap.Device.cpu)
    mapping = pycolmap.IncrementalPipelineOptions()
    mapping.num_threads = 2
    mapping.random_seed = 0
    mapping.multiple_models = False
    mapping.image_names = list(names)
    sparse = work / "sparse"
    sparse.mkdir()
    reconstructions = pycolmap.incremental_mapping(database_path, image_dir, sparse, mapping)
    if not reconstructions:
        raise RuntimeError(f"pycolmap registered no images of {image_dir}")
    best = max(reconstructions.values(), key=lambda r: r.num_reg_images())
    best.write_binary(str(work))
    shutil.rmtree(sparse)
