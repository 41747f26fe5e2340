"""The localization database: building it from photos (and SfM models), its on-disk format, subsets.

A database directory holds (format ``slimloc-localization-db``, version 1):

``manifest.json``
    format name and version, vocabulary checksum and size, the index configuration, counts,
    places (name and image count), the recommended ``--threshold`` range for keyframe selection
    (quantiles of the stored similarities), creation info and optional provenance.
``vocabulary.npz``
    the visual vocabulary (:mod:`app.core.vocabulary`), float16.
``features.npz``
    per image: name, place, original size, EXIF focal (NaN when unknown); all keypoints
    (F, 2) float32 in original pixels, descriptors (F, 128) uint8 RootSIFT x 512 (COLMAP's own
    storage: lossless for database.db features), visual words and first-level cells, and the
    per-image offsets into these arrays.
``tfidf.npz``
    the (N, K) L2-normalized tf-idf matrix (the inverted file) and the idf (K,).
``graph.npz``
    the sparse image-similarity graph, ids = image names, written with
    :func:`app.core.graph.save_similarity_npz`: ``slimloc reduce-images DB_DIR/graph.npz``.
``model/`` and ``points.npz`` (only with an SfM model)
    the COLMAP binary model whose observations refer to the stored keypoints (``point2D_idx`` =
    keypoint index), and per point the descriptor mean and diagonal variance (Park et al.
    Sec. 3.2), float16.

Everything is written into a temporary sibling directory that is renamed into place, so a
reader never sees a half-written database.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from app.core.errors import InputError
from app.core.features import ImageFeatures, descriptors_unit, image_features, list_images
from app.core.pose import PointDescriptors, point_descriptor_statistics
from app.core.retrieval import (
    inverse_document_frequency,
    similarity_matrix,
    similarity_quantiles,
    tfidf_vectors,
    word_counts,
)
from app.core.vocabulary import Vocabulary, train_vocabulary

FORMAT_NAME = "slimloc-localization-db"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"

Progress = Callable[[float, str], None] | None
ShouldStop = Callable[[], bool] | None


@dataclass(frozen=True)
class IndexConfig:
    """How a database is built.

    ``vocab_size`` words (two-level tree, :mod:`app.core.vocabulary`) trained on at most
    ``vocab_samples`` descriptors; images resized to ``max_size`` on their long side, at most
    ``max_features`` SIFT features each, refused above ``max_pixels``; the similarity graph keeps
    the ``graph_top_n`` most similar images per image above ``graph_floor``; without a
    ``database.db`` a model observation is tied to the nearest keypoint within ``associate_px``
    pixels of the working resolution.
    """

    vocab_size: int = 10000
    max_features: int = 4096
    max_size: int = 1024
    max_pixels: int = 50_000_000
    seed: int = 0
    vocab_samples: int = 200_000
    graph_top_n: int = 50
    graph_floor: float = 0.0
    associate_px: float = 2.0


@dataclass
class _Images:
    """Per-image arrays of a database (N images, F features in all)."""

    names: list[str]
    locations: list[str]
    sizes: np.ndarray  # (N, 2) int64 width, height
    focal: np.ndarray  # (N,) float64, NaN when unknown
    offsets: np.ndarray  # (N + 1,) int64
    keypoints: np.ndarray  # (F, 2) float32
    descriptors: np.ndarray  # (F, 128) uint8
    words: np.ndarray  # (F,) int32
    cells: np.ndarray  # (F,) int32
    index_by_name: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.index_by_name = {n: i for i, n in enumerate(self.names)}

    def span(self, i: int) -> slice:
        return slice(int(self.offsets[i]), int(self.offsets[i + 1]))

    def subset(self, keep: np.ndarray) -> _Images:
        spans = [np.arange(self.offsets[i], self.offsets[i + 1]) for i in keep]
        rows = np.concatenate(spans) if spans else np.zeros(0, np.int64)
        counts = np.diff(self.offsets)[keep]
        return _Images(
            [self.names[i] for i in keep],
            [self.locations[i] for i in keep],
            self.sizes[keep],
            self.focal[keep],
            np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
            self.keypoints[rows],
            self.descriptors[rows],
            self.words[rows],
            self.cells[rows],
        )


def _place_name(image_dir: Path) -> str:
    """A folder's place name: its own name, or its parent's for the common ``<place>/images``."""
    folder = image_dir.resolve()
    generic = {"images", "imgs", "photos", "pictures", "jpg", "rgb"}
    return (
        folder.parent.name if folder.name.lower() in generic and folder.parent.name else folder.name
    )


def is_database_dir(path: Path) -> bool:
    """True when ``path`` is a directory with a slimloc database manifest."""
    manifest = Path(path) / MANIFEST
    if not manifest.is_file():
        return False
    try:
        return json.loads(manifest.read_text()).get("format") == FORMAT_NAME
    except (OSError, ValueError):
        return False


# ----------------------------------------------------------------------------- building


def _image_names(image_dirs: Sequence[Path], labels: Sequence[str]) -> list[tuple[Path, str, str]]:
    """(path, database name, place) per image: file names for one folder, else place/file."""
    entries = []
    for folder, label in zip(image_dirs, labels, strict=True):
        for path in list_images(Path(folder)):
            name = path.name if len(image_dirs) == 1 else f"{label}/{path.name}"
            entries.append((path, name, label))
    seen: set[str] = set()
    for _, name, _ in entries:
        if name in seen:
            raise InputError(
                f"image {name} appears twice; give the folders distinct --location labels",
                field="location",
            )
        seen.add(name)
    return entries


def photo_paths(
    image_dirs: Sequence[Path], locations: Sequence[str] | None = None
) -> dict[str, Path]:
    """The photo file of each image name that :func:`build_database` gives these folders."""
    image_dirs = [Path(d) for d in image_dirs]
    labels = list(locations) if locations is not None else [_place_name(d) for d in image_dirs]
    return {name: path for path, name, _ in _image_names(image_dirs, labels)}


def stored_image_names(path: Path) -> list[str]:
    """The image names of a database directory, read without opening the rest of it."""
    with np.load(Path(path) / "features.npz", allow_pickle=False) as data:
        return [str(n) for n in data["names"]]


def _model_image_lookup(
    model, entries: list[tuple[Path, str, str]], model_path: Path, places: set[str] | None
) -> dict[int, int]:
    """model image_id -> database image index, matching by database name or unique file name."""
    by_name = {
        name: i for i, (_, name, place) in enumerate(entries) if places is None or place in places
    }
    by_file: dict[str, list[int]] = {}
    for i, (path, _, place) in enumerate(entries):
        if places is None or place in places:
            by_file.setdefault(path.name, []).append(i)
    lookup, missing = {}, []
    for image in model.images.values():
        if image.name in by_name:
            lookup[image.image_id] = by_name[image.name]
        elif len(by_file.get(Path(image.name).name, [])) == 1:
            lookup[image.image_id] = by_file[Path(image.name).name][0]
        else:
            missing.append(image.name)
    if missing:
        shown = ", ".join(sorted(missing)[:5])
        raise InputError(
            f"model {model_path} has {len(missing)} image(s) not in the image folder(s): {shown}"
            f"{' ...' if len(missing) > 5 else ''}",
            field="model",
            code="model_mismatch",
        )
    return lookup


def _colmap_database_features(
    db_path: Path,
    model,
    lookup: dict[int, int],
) -> dict[int, ImageFeatures]:
    """Keypoints/descriptors of the model's images from its COLMAP ``database.db``, by DB index."""
    import pycolmap

    out: dict[int, ImageFeatures] = {}
    database = pycolmap.Database.open(str(db_path))
    try:
        for image_id, index in lookup.items():
            image = model.images[image_id]
            camera = model.cameras[image.camera_id]
            try:
                record = database.read_image_with_name(image.name)
            except Exception:  # noqa: BLE001 - pycolmap raises a plain error for unknown names
                record = None
            if record is None:
                raise InputError(
                    f"{db_path} has no features for model image {image.name}",
                    field="model",
                    code="model_mismatch",
                )
            keypoints = np.asarray(database.read_keypoints(record.image_id))[:, :2]
            descriptors = np.asarray(database.read_descriptors(record.image_id).data)
            if descriptors.dtype != np.uint8 or descriptors.shape[1] != 128:
                raise InputError(f"{db_path}: expected SIFT uint8 descriptors", field="model")
            out[index] = ImageFeatures(
                keypoints.astype(np.float32),
                np.ascontiguousarray(descriptors),
                int(camera.width),
                int(camera.height),
                None,
            )
    finally:
        database.close()
    return out


def _find_colmap_database(model_path: Path) -> Path | None:
    for candidate in (
        model_path / "database.db",
        model_path.parent / "database.db",
        model_path.parent.parent / "database.db",
    ):
        if candidate.is_file():
            return candidate
    return None


def _associate_observations(
    model,
    lookup: dict[int, int],
    images_features: list[ImageFeatures],
    config: IndexConfig,
    exact: set[int],
):
    """Tie each model observation to a stored keypoint of its image.

    Images whose features came from the model's ``database.db`` (``exact``) use the
    observation's own keypoint index. Otherwise the nearest stored keypoint within
    ``config.associate_px`` working-resolution pixels is used (the model's 2D positions are first
    rescaled when its camera has another size than the photo); observations with no keypoint that
    close are dropped, and when two observations of an image claim one keypoint the closer wins;
    points left with fewer than two observations are dropped.
    Returns the model restricted to the associated observations, with ``obs_keypoint`` = stored
    keypoint index and ``ModelImage.keypoints`` = the stored keypoints.
    """
    from scipy.spatial import cKDTree

    from app.core.sfm_io import SfmModel

    keep = np.zeros(model.num_observations, bool)
    keypoint = np.full(model.num_observations, -1, np.int64)
    obs_image = np.asarray(model.obs_image_id)
    for image_id, index in lookup.items():
        rows = np.flatnonzero(obs_image == image_id)
        if len(rows) == 0:
            continue
        feats = images_features[index]
        if index in exact:
            k = np.asarray(model.obs_keypoint)[rows]
            ok = (k >= 0) & (k < len(feats))
            keep[rows[ok]] = True
            keypoint[rows[ok]] = k[ok]
            continue
        if len(feats) == 0:
            continue
        camera = model.cameras[model.images[image_id].camera_id]
        sx, sy = feats.width / camera.width, feats.height / camera.height
        if abs(sx - sy) > 0.01 * max(sx, sy):
            raise InputError(
                f"model image {model.images[image_id].name} is {camera.width}x{camera.height} "
                f"but the photo is {feats.width}x{feats.height} (another aspect ratio)",
                field="model",
                code="model_mismatch",
            )
        xy = np.asarray(model.obs_xy)[rows] * [sx, sy]
        radius = config.associate_px * max(feats.width, feats.height) / config.max_size
        distance, nearest = cKDTree(feats.keypoints).query(xy, distance_upper_bound=radius)
        ok = np.isfinite(distance)
        # One keypoint, one observation: the closest claim wins.
        order = np.lexsort((distance[ok], nearest[ok]))
        cand = rows[ok][order]
        near = nearest[ok][order]
        first = np.concatenate([[True], near[1:] != near[:-1]]) if len(near) else near.astype(bool)
        keep[cand[first]] = True
        keypoint[cand[first]] = near[first]
    images = {}
    for image_id, image in model.images.items():
        if image_id in lookup:
            image = _replace(
                image, keypoints=images_features[lookup[image_id]].keypoints.astype(np.float64)
            )
        images[image_id] = image
    # A point needs two observations to have been triangulated (and a descriptor variance).
    point_has = np.bincount(np.asarray(model.obs_point)[keep], minlength=model.num_points) >= 2
    restricted = SfmModel(
        cameras=dict(model.cameras),
        images=images,
        point_ids=np.asarray(model.point_ids),
        xyz=np.asarray(model.xyz),
        rgb=np.asarray(model.rgb),
        obs_point=np.asarray(model.obs_point)[keep],
        obs_image_id=obs_image[keep],
        obs_keypoint=keypoint[keep],
        obs_xy=np.asarray(model.obs_xy)[keep],
        descriptors=None,
    )
    return _drop_points(restricted, point_has)


def _replace(obj, **changes):
    import dataclasses

    return dataclasses.replace(obj, **changes)


def _drop_points(model, keep_mask: np.ndarray):
    """Model without the points where ``keep_mask`` is False (observations re-indexed)."""
    from app.core.sfm_io import select_points

    return select_points(model, np.asarray(model.point_ids)[keep_mask])


def _merge_models(models: list):
    """One SfmModel from several (one per place), with camera, image and point ids offset."""
    from app.core.sfm_io import SfmModel

    if len(models) == 1:
        return models[0]
    cameras, images = {}, {}
    parts: dict[str, list[np.ndarray]] = {
        k: []
        for k in ("point_ids", "xyz", "rgb", "obs_point", "obs_image_id", "obs_keypoint", "obs_xy")
    }
    cam_base = img_base = pt_base = 0
    point_count = 0
    for model in models:
        cam_map = {cid: cam_base + i + 1 for i, cid in enumerate(sorted(model.cameras))}
        img_map = {iid: img_base + i + 1 for i, iid in enumerate(sorted(model.images))}
        for cid, camera in model.cameras.items():
            cameras[cam_map[cid]] = _replace(camera, camera_id=cam_map[cid])
        for iid, image in model.images.items():
            images[img_map[iid]] = _replace(
                image, image_id=img_map[iid], camera_id=cam_map[image.camera_id]
            )
        pid = np.asarray(model.point_ids, dtype=np.int64)
        parts["point_ids"].append(pt_base + np.arange(1, len(pid) + 1))
        parts["xyz"].append(np.asarray(model.xyz))
        parts["rgb"].append(np.asarray(model.rgb))
        parts["obs_point"].append(np.asarray(model.obs_point, dtype=np.int64) + point_count)
        parts["obs_image_id"].append(
            np.array([img_map[int(i)] for i in model.obs_image_id], dtype=np.int64)
        )
        parts["obs_keypoint"].append(np.asarray(model.obs_keypoint, dtype=np.int64))
        parts["obs_xy"].append(np.asarray(model.obs_xy))
        cam_base += len(cam_map)
        img_base += len(img_map)
        pt_base += len(pid)
        point_count += len(pid)
    return SfmModel(
        cameras=cameras,
        images=images,
        **{k: np.concatenate(v) for k, v in parts.items()},
        descriptors=None,
    )


def _observation_feature_rows(model, images: _Images) -> np.ndarray:
    """(O,) row in the stored feature arrays of each model observation's keypoint."""
    image_ids = np.array(sorted(model.images), dtype=np.int64)
    base = np.empty(len(image_ids), np.int64)
    for k, image_id in enumerate(image_ids):
        index = images.index_by_name.get(model.images[int(image_id)].name)
        if index is None:
            raise InputError(
                f"model image {model.images[int(image_id)].name} has no stored features",
                field="model",
            )
        base[k] = images.offsets[index]
    obs_image = np.asarray(model.obs_image_id, dtype=np.int64)
    return base[np.searchsorted(image_ids, obs_image)] + np.asarray(
        model.obs_keypoint, dtype=np.int64
    )


def _point_statistics(model, images: _Images) -> PointDescriptors:
    """Descriptor statistics per point of ``model`` (Park et al. Sec. 3.2)."""
    rows = _observation_feature_rows(model, images)
    return point_descriptor_statistics(model.obs_point, images.descriptors[rows], model.num_points)


def _rename_model_images(model, names_by_id: dict[int, str]):
    images = {iid: _replace(img, name=names_by_id[iid]) for iid, img in model.images.items()}
    return _replace(model, images=images)


def build_database(
    image_dirs: Sequence[Path],
    output: Path,
    *,
    model_path: Path | None = None,
    locations: Sequence[str] | None = None,
    config: IndexConfig = IndexConfig(),
    vocabulary_path: Path | None = None,
    should_stop: ShouldStop = None,
    progress: Progress = None,
    model_paths: Sequence[Path | None] | None = None,
) -> Path:
    """Index photos (and optionally SfM models) into a database directory, written atomically.

    Each folder of ``image_dirs`` is a place named after the folder, or ``locations[i]``.
    ``model_path`` is one model for all folders (its images matched by name); ``model_paths``
    gives one model (or None) per folder instead, for several places with their own models.
    With a model's ``database.db`` beside it (in the model folder or up to two levels above),
    its keypoints and descriptors are used for the model's images, so 2D-3D correspondences are
    exact. ``vocabulary_path`` reuses a vocabulary (a ``vocabulary.npz`` or a database directory)
    instead of training one. Returns ``output``.
    """
    started = time.perf_counter()
    image_dirs = [Path(d) for d in image_dirs]
    if not image_dirs:
        raise InputError("give at least one folder of images", field="images")
    labels = list(locations) if locations is not None else [_place_name(d) for d in image_dirs]
    if len(labels) != len(image_dirs):
        raise InputError(
            f"{len(labels)} location labels for {len(image_dirs)} image folders",
            field="location",
        )
    if model_path is not None and model_paths is not None:
        raise InputError("give either one model or one model per folder", field="model")
    if model_paths is not None and len(model_paths) != len(image_dirs):
        raise InputError(f"{len(model_paths)} models for {len(image_dirs)} folders", field="model")
    output = Path(output)
    _check_output(output)
    entries = _image_names(image_dirs, labels)
    report = progress or (lambda fraction, stage: None)

    # Models and, where a database.db exists, their exact features.
    model_specs: list[tuple[Path, set[str] | None]] = []
    if model_path is not None:
        model_specs.append((Path(model_path), None))
    elif model_paths is not None:
        model_specs += [(Path(p), {labels[i]}) for i, p in enumerate(model_paths) if p is not None]
    loaded = []
    features: dict[int, ImageFeatures] = {}
    exact: set[int] = set()
    for path, places in model_specs:
        from app.core.sfm_io import read_model

        model = read_model(path)
        lookup = _model_image_lookup(model, entries, path, places)
        colmap_db = _find_colmap_database(path)
        if colmap_db is not None:
            from_db = _colmap_database_features(colmap_db, model, lookup)
            features.update(from_db)
            exact.update(from_db)
        loaded.append((model, lookup))

    timings = {"features_s": 0.0}
    t0 = time.perf_counter()
    for i, (path, _, _) in enumerate(entries):
        if should_stop is not None and should_stop():
            raise InterruptedError("indexing cancelled")
        if i not in features:
            features[i] = image_features(
                path,
                name=str(path),
                max_size=config.max_size,
                max_features=config.max_features,
                max_pixels=config.max_pixels,
            )
        report(0.7 * (i + 1) / len(entries), "features")
    timings["features_s"] = time.perf_counter() - t0
    ordered = [features[i] for i in range(len(entries))]

    t0 = time.perf_counter()
    if vocabulary_path is not None:
        vocabulary = load_vocabulary(Path(vocabulary_path))
    else:
        report(0.7, "vocabulary")
        sample = _vocabulary_sample(ordered, config)
        vocabulary = train_vocabulary(
            sample,
            config.vocab_size,
            seed=config.seed,
            max_samples=config.vocab_samples,
            should_stop=should_stop,
        )
    timings["vocabulary_s"] = time.perf_counter() - t0

    report(0.85, "quantize")
    t0 = time.perf_counter()
    descriptors = (
        np.concatenate([f.descriptors for f in ordered])
        if ordered
        else np.zeros((0, 128), np.uint8)
    )
    words, cells = vocabulary.assign(descriptors_unit(descriptors))
    counts = np.array([len(f) for f in ordered], dtype=np.int64)
    images = _Images(
        names=[e[1] for e in entries],
        locations=[e[2] for e in entries],
        sizes=np.array([[f.width, f.height] for f in ordered], dtype=np.int64).reshape(-1, 2),
        focal=np.array([np.nan if f.focal_px is None else f.focal_px for f in ordered]),
        offsets=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        keypoints=np.concatenate([f.keypoints for f in ordered]).astype(np.float32),
        descriptors=descriptors,
        words=words,
        cells=cells,
    )
    timings["quantize_s"] = time.perf_counter() - t0

    model = None
    if loaded:
        report(0.9, "model")
        associated = []
        for part, lookup in loaded:
            part = _associate_observations(part, lookup, ordered, config, exact)
            associated.append(
                _rename_model_images(part, {iid: entries[idx][1] for iid, idx in lookup.items()})
            )
        model = _merge_models(associated)

    idf = inverse_document_frequency(
        word_counts(_split(images.words, images.offsets), vocabulary.size)
    )
    created = {
        "at": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "slimloc": _package_version(),
        "host": platform.node(),
        "build_s": None,
        "timings": timings,
        "inputs": [str(d) for d in image_dirs],
        "model": [str(p) for p, _ in model_specs],
        "vocabulary_source": str(vocabulary_path) if vocabulary_path else "trained",
    }
    _write_database(
        output, images, vocabulary, idf, model, config, created, provenance=None, started=started
    )
    report(1.0, "done")
    return output


def _split(values: np.ndarray, offsets: np.ndarray) -> list[np.ndarray]:
    return [values[offsets[i] : offsets[i + 1]] for i in range(len(offsets) - 1)]


def _vocabulary_sample(features: list[ImageFeatures], config: IndexConfig) -> np.ndarray:
    """Unit descriptors to train on: an equal share per image, up to ``vocab_samples``."""
    rng = np.random.default_rng(config.seed)
    per_image = max(1, config.vocab_samples // max(1, len(features)))
    parts = []
    for f in features:
        d = f.descriptors
        if len(d) > per_image:
            d = d[np.sort(rng.choice(len(d), per_image, replace=False))]
        parts.append(d)
    return descriptors_unit(np.concatenate(parts)) if parts else np.zeros((0, 128), np.float32)


def load_vocabulary(path: Path) -> Vocabulary:
    """A vocabulary from a ``vocabulary.npz`` or from a database directory (checksum checked)."""
    if is_database_dir(path):
        manifest = read_manifest(path)
        vocabulary = Vocabulary.load(path / "vocabulary.npz")
        if vocabulary.checksum != manifest["vocabulary"]["checksum"]:
            raise InputError(
                f"{path}: vocabulary.npz does not match its manifest's checksum", field="vocabulary"
            )
        return vocabulary
    if Path(path).is_file():
        return Vocabulary.load(Path(path))
    raise InputError(
        f"{path} is neither a vocabulary file nor a slimloc database", field="vocabulary"
    )


def _package_version() -> str:
    try:
        from importlib.metadata import version

        return version("slimloc")
    except Exception:  # noqa: BLE001 - running from a checkout without installation
        return "unknown"


def _check_output(output: Path) -> None:
    if output.exists() and not (
        output.is_dir() and (not any(output.iterdir()) or is_database_dir(output))
    ):
        raise InputError(
            f"{output} exists and is not a slimloc database; choose a new output folder",
            field="output",
        )


def _write_database(
    output: Path,
    images: _Images,
    vocabulary: Vocabulary,
    idf: np.ndarray,
    model,
    config: IndexConfig | dict,
    created: dict,
    *,
    provenance: dict | None,
    started: float,
) -> None:
    from app.core.graph import save_similarity_npz

    output = Path(output)
    _check_output(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{output.name}.", dir=output.parent))
    try:
        vocabulary.save(work / "vocabulary.npz")
        np.savez(
            work / "features.npz",
            names=np.array(images.names, dtype=str),
            locations=np.array(images.locations, dtype=str),
            sizes=images.sizes,
            focal=images.focal,
            offsets=images.offsets,
            keypoints=images.keypoints,
            descriptors=images.descriptors,
            words=images.words.astype(np.int32),
            cells=images.cells.astype(np.int32),
        )
        counts = word_counts(_split(images.words, images.offsets), vocabulary.size)
        tfidf = tfidf_vectors(counts, idf)
        sp.save_npz(work / "tfidf.npz", tfidf.astype(np.float32))
        np.save(work / "idf.npy", idf)
        cfg = asdict(config) if isinstance(config, IndexConfig) else dict(config)
        similarity = similarity_matrix(
            tfidf, top_n=cfg.get("graph_top_n", 50), floor=cfg.get("graph_floor", 0.0)
        )
        save_similarity_npz(work / "graph.npz", similarity, images.names)
        n_points = 0
        if model is not None:
            from app.core.sfm_io import write_colmap_model

            stats = _point_statistics(model, images)
            np.savez(
                work / "points.npz",
                point_ids=np.asarray(model.point_ids, dtype=np.int64),
                mean=stats.mean.astype(np.float16),
                variance=stats.variance.astype(np.float16),
                num_observations=stats.num_observations,
            )
            write_colmap_model(model, work / "model")
            n_points = int(model.num_points)
        places = []
        for place in dict.fromkeys(images.locations):
            places.append({"name": place, "images": images.locations.count(place)})
        quantiles = similarity_quantiles(similarity)
        manifest = {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "vocabulary": {
                "checksum": vocabulary.checksum,
                "size": vocabulary.size,
                "cells": vocabulary.num_cells,
            },
            "config": cfg,
            "counts": {
                "images": len(images.names),
                "features": int(len(images.keypoints)),
                "points": n_points,
                "observations": int(model.num_observations) if model is not None else 0,
                "graph_edges": int(sp.triu(similarity, k=1).nnz),
            },
            "places": places,
            "graph": {
                "file": "graph.npz",
                "similarity_quantiles": quantiles,
                # Edges above the median keep the graph sparse yet connected in our sets; the
                # 90 % quantile is where keyframe sets stop shrinking. Without a threshold a
                # reduction takes the 70 % quantile of the within-place edges (docs/keyframes.md)
                "recommended_threshold_range": [quantiles.get("q50"), quantiles.get("q90")]
                if quantiles
                else None,
            },
            "idf": "kept from the parent database" if provenance else "computed on these images",
            "created": {**created, "build_s": round(time.perf_counter() - started, 3)},
            "provenance": provenance,
        }
        (work / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
        for item in work.iterdir():
            if item.is_file():
                with open(item, "rb") as handle:
                    os.fsync(handle.fileno())
        _swap_into_place(work, output)
    finally:
        if work.exists():
            shutil.rmtree(work, ignore_errors=True)


def _swap_into_place(work: Path, output: Path) -> None:
    if output.exists():
        # Replace an existing database: move it aside first so rename never merges directories.
        old = Path(tempfile.mkdtemp(prefix=f".{output.name}.old.", dir=output.parent))
        os.replace(output, old / "db")
        os.replace(work, output)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(work, output)


def read_manifest(path: Path) -> dict:
    """The manifest of database directory ``path``; InputError when it is not one."""
    manifest_path = Path(path) / MANIFEST
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, ValueError) as error:
        raise InputError(
            f"{path} is not a slimloc database (no readable {MANIFEST})",
            field=str(path),
            code="not_a_database",
        ) from error
    if manifest.get("format") != FORMAT_NAME:
        raise InputError(
            f"{path} is not a slimloc database", field=str(path), code="not_a_database"
        )
    if manifest.get("format_version") != FORMAT_VERSION:
        raise InputError(
            f"{path} has database format version {manifest.get('format_version')}; this slimloc "
            f"reads version {FORMAT_VERSION}",
            field=str(path),
            code="not_a_database",
        )
    return manifest


# ----------------------------------------------------------------------------- reading


class LocalizationDatabase:
    """An opened database directory (see the module docstring for the format)."""

    def __init__(
        self,
        path: Path,
        manifest: dict,
        vocabulary: Vocabulary,
        images: _Images,
        tfidf: sp.csr_matrix,
        idf: np.ndarray,
        model,
        points: PointDescriptors | None,
        point_feature_rows: np.ndarray | None,
    ):
        self.path = Path(path)
        self.manifest = manifest
        self.vocabulary = vocabulary
        self.images = images
        self.tfidf = tfidf
        self.idf = idf
        self.model = model
        self.points = points
        self._point_feature_rows = point_feature_rows

    @property
    def image_names(self) -> list[str]:
        return self.images.names

    @property
    def locations(self) -> list[str]:
        return self.images.locations

    @property
    def config(self) -> IndexConfig:
        known = {
            k: v
            for k, v in self.manifest["config"].items()
            if k in IndexConfig.__dataclass_fields__
        }
        return IndexConfig(**known)

    @property
    def vocabulary_checksum(self) -> str:
        return self.manifest["vocabulary"]["checksum"]

    @classmethod
    def open(cls, path: Path) -> LocalizationDatabase:
        """Open a database directory; InputError when it is not one (or is damaged)."""
        path = Path(path)
        manifest = read_manifest(path)
        try:
            vocabulary = Vocabulary.load(path / "vocabulary.npz")
            if vocabulary.checksum != manifest["vocabulary"]["checksum"]:
                raise InputError(
                    f"{path}: vocabulary.npz does not match the manifest's checksum",
                    field=str(path),
                    code="not_a_database",
                )
            with np.load(path / "features.npz", allow_pickle=False) as data:
                images = _Images(
                    [str(n) for n in data["names"]],
                    [str(x) for x in data["locations"]],
                    data["sizes"],
                    data["focal"],
                    data["offsets"],
                    data["keypoints"],
                    data["descriptors"],
                    data["words"],
                    data["cells"],
                )
            tfidf = sp.csr_matrix(sp.load_npz(path / "tfidf.npz"), dtype=np.float64)
            idf = np.load(path / "idf.npy")
            model = points = rows = None
            if (path / "model").is_dir():
                from app.core.sfm_io import read_model

                model = read_model(path / "model")
                with np.load(path / "points.npz", allow_pickle=False) as data:
                    order = _align_points(data["point_ids"], np.asarray(model.point_ids), path)
                    points = PointDescriptors(
                        data["mean"][order].astype(np.float32),
                        data["variance"][order].astype(np.float32),
                        data["num_observations"][order],
                    )
                rows = _observation_feature_rows(model, images)
                model.descriptors = images.descriptors[rows]
        except (OSError, KeyError, ValueError) as error:
            if isinstance(error, InputError):
                raise
            raise InputError(
                f"{path}: damaged slimloc database ({error})",
                field=str(path),
                code="not_a_database",
            ) from error
        return cls(path, manifest, vocabulary, images, tfidf, idf, model, points, rows)

    def check_same_vocabulary(self, other: LocalizationDatabase) -> None:
        """InputError unless ``other`` was built with this database's vocabulary."""
        if other.vocabulary_checksum != self.vocabulary_checksum:
            raise InputError(
                f"{other.path} was built with another vocabulary (checksum "
                f"{other.vocabulary_checksum[:12]}) than {self.path} "
                f"({self.vocabulary_checksum[:12]}); rebuild it with --vocabulary {self.path}",
                field=str(other.path),
                code="vocabulary_mismatch",
            )

    def similarity_graph(self, *, threshold: float | None = None, within_places: bool = True):
        """The stored tf-idf similarity graph (ids = image names), edges >= ``threshold`` if given.

        With ``within_places`` (the default) edges between images of different places are
        dropped: Havlena et al. select the CDS of each collection and take the union (Sec. 3.2),
        and an image of one landmark must never be "covered" by a look-alike of another, or a
        whole place can vanish from the reduced database.
        """
        from app.core.graph import read_graph

        graph = read_graph(self.path / "graph.npz", threshold=threshold)
        return self._within_places(graph) if within_places else graph

    def covisibility_graph(self, *, threshold: float | None = None, within_places: bool = True):
        """The graph of shared 3D points (ids = image names): edge weight = points both images
        observe in the database's SfM model, edges where that is >= ``threshold`` (default 1).

        The geometrically verified version of :meth:`similarity_graph` (see
        :func:`app.core.graph.covisibility_graph`); images the model does not register have no
        edges. ``within_places`` as there. InputError without a model.
        """
        from app.core.graph import SimilarityGraph, covisibility_graph
        from app.core.pointcover import visibility_matrix

        if self.model is None or self.model.num_points == 0:
            raise InputError(
                "the co-visibility graph needs a database with an SfM model; use the tf-idf "
                "graph otherwise",
                field="graph",
            )
        if threshold is not None and not threshold >= 0:
            raise InputError(
                f"the co-visibility threshold is a number of shared points >= 0, got {threshold}",
                field="threshold",
            )
        visibility, image_ids = visibility_matrix(self.model)
        index = self.images.index_by_name
        rows = np.array(
            [index.get(self.model.images[int(i)].name, -1) for i in image_ids], dtype=np.int64
        )
        known = np.flatnonzero(rows >= 0)
        # Model rows -> database image rows; database images the model lacks get empty rows.
        placed = sp.csr_matrix(
            (np.ones(known.size), (rows[known], known)),
            shape=(len(self.image_names), rows.size),
        )
        shared = covisibility_graph(
            placed @ visibility, min_shared=max(1, math.ceil(threshold or 1))
        )
        graph = SimilarityGraph(ids=list(self.image_names), adjacency=shared)
        return self._within_places(graph) if within_places else graph

    def keyframe_graph(self, *, graph: str = "tfidf", threshold: float | None = None):
        """The graph a keyframe reduction of this database covers, and the threshold applied.

        ``graph``: "tfidf" (:meth:`similarity_graph`) or "covisibility"
        (:meth:`covisibility_graph`), edges within places. With ``threshold`` None the default
        of :func:`app.core.graph.default_threshold` is applied (never every stored edge: that
        graph's dominating set does not localize). Returns ``(SimilarityGraph, threshold)``.
        """
        from app.core.graph import default_threshold, threshold_graph

        if graph not in ("tfidf", "covisibility"):
            raise InputError(f"must be tfidf or covisibility, not {graph!r}", field="graph")
        if graph == "covisibility":
            if threshold is not None:
                return self.covisibility_graph(threshold=threshold), float(threshold)
            every = self.covisibility_graph()
        else:
            if threshold is not None:
                return self.similarity_graph(threshold=threshold), float(threshold)
            every = self.similarity_graph()
        chosen = default_threshold(every)
        return threshold_graph(every, chosen), chosen

    def _within_places(self, graph):  # noqa: ANN001, ANN202 - SimilarityGraph, local import
        """``graph`` without its edges between images of different places."""
        from app.core.graph import SimilarityGraph

        if len(set(self.locations)) < 2:
            return graph
        place_of = dict(zip(self.image_names, self.locations, strict=True))
        places = np.array([place_of[vertex] for vertex in graph.ids])
        edges = graph.adjacency.tocoo()
        same = places[edges.row] == places[edges.col]
        within = sp.csr_matrix(
            (edges.data[same], (edges.row[same], edges.col[same])), shape=edges.shape
        )
        within.eliminate_zeros()
        # Built directly: a database whose places are one image each has no edge left, and that
        # is a valid graph here (every image is uncoverable), not an input error.
        return SimilarityGraph(
            ids=graph.ids,
            adjacency=within,
            self_loops_ignored=graph.self_loops_ignored,
            duplicate_edges_ignored=graph.duplicate_edges_ignored,
        )

    def image_features(self, index: int) -> ImageFeatures:
        span = self.images.span(index)
        width, height = (int(v) for v in self.images.sizes[index])
        focal = float(self.images.focal[index])
        return ImageFeatures(
            self.images.keypoints[span],
            self.images.descriptors[span],
            width,
            height,
            None if np.isnan(focal) else focal,
        )

    def write_subset(
        self,
        output: Path,
        *,
        keep_images: Sequence[str] | None = None,
        keep_point_ids: Sequence[int] | None = None,
        provenance: dict | None = None,
    ) -> Path:
        """A new database with only ``keep_images`` and/or only the points ``keep_point_ids``.

        Keeping images (keyframes) also reduces the model to the submodel of Havlena et al.
        Sec. 3.4: the other cameras are removed, with the points left with fewer than two
        observations, and point descriptor statistics are recomputed from the remaining
        observations. Keeping points (Park et al.) leaves the other points out. The vocabulary
        and the idf are kept from this database (the idf of the full collection is the better
        estimate of how common a word is, and stored tf-idf rows stay exact); the similarity graph
        is this graph restricted to the kept images. Written atomically; returns ``output``.
        """
        started = time.perf_counter()
        keep = np.arange(len(self.images.names))
        if keep_images is not None:
            unknown = [n for n in keep_images if n not in self.images.index_by_name]
            if unknown:
                raise InputError(
                    f"{len(unknown)} unknown image name(s), e.g. {unknown[0]!r}",
                    field="keep_images",
                )
            keep = np.array(
                sorted({self.images.index_by_name[n] for n in keep_images}), dtype=np.int64
            )
            if len(keep) == 0:
                raise InputError("keep at least one image", field="keep_images")
        images = self.images.subset(keep)
        model = self.model
        if model is not None:
            from app.core.sfm_io import select_points, submodel

            model = _replace(model, descriptors=None)
            if keep_images is not None:
                kept_names = set(images.names)
                model = submodel(
                    model, [iid for iid, img in model.images.items() if img.name in kept_names]
                )
            if keep_point_ids is not None:
                wanted = np.asarray(list(keep_point_ids), dtype=np.int64)
                unknown = np.setdiff1d(wanted, np.asarray(self.model.point_ids))
                if len(unknown):
                    raise InputError(
                        f"{len(unknown)} unknown point id(s), e.g. {unknown[0]}",
                        field="keep_point_ids",
                    )
                model = select_points(model, wanted)
        elif keep_point_ids is not None:
            raise InputError(f"{self.path} has no 3D points to keep", field="keep_point_ids")
        created = {
            **self.manifest.get("created", {}),
            "at": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "subset_of": str(self.path),
        }
        prov = dict(provenance or {})
        prov.setdefault("parent", str(self.path))
        prov.setdefault("parent_counts", self.manifest["counts"])
        _write_database(
            Path(output),
            images,
            self.vocabulary,
            self.idf,
            model,
            self.manifest["config"],
            created,
            provenance=prov,
            started=started,
        )
        return Path(output)

    def stats(self) -> dict:
        size = sum(p.stat().st_size for p in self.path.rglob("*") if p.is_file())
        return {
            "images": len(self.images.names),
            "points": int(self.model.num_points) if self.model is not None else 0,
            "observations": int(self.model.num_observations) if self.model is not None else 0,
            "features": int(len(self.images.keypoints)),
            "places": [p["name"] for p in self.manifest["places"]],
            "vocabulary_size": self.vocabulary.size,
            "bytes": int(size),
        }


def _align_points(stored_ids: np.ndarray, model_ids: np.ndarray, path: Path) -> np.ndarray:
    """Row of each model point in points.npz (same ids, possibly another order)."""
    order = np.argsort(stored_ids)
    pos = np.searchsorted(stored_ids[order], model_ids)
    pos = np.clip(pos, 0, len(order) - 1)
    if len(model_ids) and not np.array_equal(stored_ids[order][pos], model_ids):
        raise InputError(
            f"{path}: points.npz does not match model/", field=str(path), code="not_a_database"
        )
    return order[pos]
