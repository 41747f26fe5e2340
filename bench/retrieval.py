"""Benchmark of indexing, place recognition and pose, against COLMAP's vocabulary tree.

    .venv/bin/python bench/retrieval.py [--datasets ../shared/datasets] [--work DIR]

Inputs: the five photo sets of ../shared/datasets as five places; every fourth photo of each set
(index 1, 5, 9, ...) is a query, the others form the database.

Prints one Markdown table:
- index build time per image, against SIFT extraction alone on the same photos (same run);
- per-query time split into features, retrieval, verification and pose (median and 90th
  percentile), for place recognition (database without 3D points) and with pose (lund_door and
  strecha_fountain_P11 with pycolmap models of their database photos);
- retrieval recall@1 and @5 of our tf-idf ranking, and of COLMAP's vocabulary tree built on the
  same descriptors in the same run (pycolmap ``VisualIndex.build`` + ``write``, then
  ``VocabTreePairGenerator(options, database, query_image_ids).all_pairs()``), against the
  query-database pairs that COLMAP's own matching and geometric verification
  (``match_image_pairs``, all query x database pairs) finds with at least 15 inlier matches.
Wall-clock timings on a shared machine are noisy: CPU (process) times are printed beside them.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import shutil
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.core.database import IndexConfig, LocalizationDatabase, build_database  # noqa: E402
from app.core.features import descriptors_unit, image_features, list_images  # noqa: E402
from app.core.localize import Localizer  # noqa: E402
from app.core.vocabulary import single_threaded  # noqa: E402

SETS = ("lund_door", "sacre_coeur", "sceaux_castle", "strecha_castle_P30", "strecha_fountain_P11")
WITH_MODEL = ("lund_door", "strecha_fountain_P11")
MIN_VERIFIED_INLIERS = 15  # COLMAP's TwoViewGeometryOptions.min_num_inliers


def machine() -> str:
    cpu = "unknown CPU"
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
    return f"{os.cpu_count()} x {cpu}"


def versions() -> str:
    import cv2
    import faiss
    import pycolmap

    return (
        f"Python {platform.python_version()}, numpy {np.__version__}, OpenCV {cv2.__version__}"
        f", faiss {faiss.__version__}, pycolmap {pycolmap.__version__}"
    )


def split(datasets: Path, work: Path) -> tuple[dict[str, Path], list[tuple[str, Path]]]:
    """Database folders (symlinks) per place and (place, path) queries."""
    folders, queries = {}, []
    for name in SETS:
        images = list_images(datasets / name / "images")
        folder = work / "places" / name
        folder.mkdir(parents=True, exist_ok=True)
        for i, path in enumerate(images):
            if i % 4 == 1:
                queries.append((name, path))
            elif not (folder / path.name).exists():
                (folder / path.name).symlink_to(path.resolve())
        folders[name] = folder
    return folders, queries


class Clock:
    def __enter__(self):
        self.wall, self.cpu = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.wall
        self.cpu = time.process_time() - self.cpu


def pct(values, q) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q)) if len(values) else float("nan")


def colmap_database(path: Path, entries: list[tuple[str, object]]) -> dict[str, int]:
    """A COLMAP database.db holding our keypoints and descriptors; name -> image id."""
    import pycolmap

    if path.exists():
        path.unlink()
    database = pycolmap.Database.open(str(path))
    ids = {}
    try:
        for name, features in entries:
            camera = pycolmap.Camera(
                model="SIMPLE_RADIAL",
                width=features.width,
                height=features.height,
                params=[
                    1.2 * max(features.width, features.height),
                    features.width / 2,
                    features.height / 2,
                    0.0,
                ],
            )
            camera_id = database.write_camera(camera)
            image_id = database.write_image(pycolmap.Image(name=name, camera_id=camera_id))
            database.write_keypoints(image_id, features.keypoints.astype(np.float32))
            database.write_descriptors(
                image_id,
                pycolmap.FeatureDescriptors(
                    pycolmap.FeatureExtractorType.SIFT, np.ascontiguousarray(features.descriptors)
                ),
            )
            ids[name] = image_id
    finally:
        database.close()
    return ids


def verified_pairs(
    db_path: Path, work: Path, ids: dict[str, int], queries: list[str], database_names: list[str]
) -> dict[str, set[str]]:
    """Query -> database images with >= 15 inliers after COLMAP matching + verification."""
    import pycolmap

    pairs_file = work / "pairs.txt"
    pairs_file.write_text("".join(f"{q} {d}\n" for q in queries for d in database_names))
    pairing = pycolmap.ImportedPairingOptions()
    pairing.match_list_path = str(pairs_file)
    matching = pycolmap.FeatureMatchingOptions()
    matching.num_threads = 2
    pycolmap.match_image_pairs(
        str(db_path), matching_options=matching, pairing_options=pairing, device=pycolmap.Device.cpu
    )
    name_of = {v: k for k, v in ids.items()}
    relevant: dict[str, set[str]] = {q: set() for q in queries}
    database = pycolmap.Database.open(str(db_path))
    try:
        pair_ids, counts = database.read_two_view_geometry_num_inliers()
        for pair_id, count in zip(pair_ids, counts, strict=True):
            if count < MIN_VERIFIED_INLIERS:
                continue
            a, b = pycolmap.pair_id_to_image_pair(pair_id)
            na, nb = name_of[int(a)], name_of[int(b)]
            if na in relevant and nb not in relevant:
                relevant[na].add(nb)
            elif nb in relevant and na not in relevant:
                relevant[nb].add(na)
    finally:
        database.close()
    return relevant


def colmap_ranking(
    db_path: Path,
    work: Path,
    ids: dict[str, int],
    queries: list[str],
    database_names: list[str],
    database_features,
    words: int,
) -> tuple[dict[str, list[str]], float, float]:
    """COLMAP vocabulary-tree top-5 per query, build time, and query time per query."""
    import pycolmap

    training = np.concatenate([f.descriptors for f in database_features]).astype(np.float32)
    index = pycolmap.VisualIndex.create(128, 64)
    options = pycolmap.VisualIndex.BuildOptions()
    options.num_visual_words = words
    options.num_threads = 1
    with Clock() as build:
        index.build(
            options, pycolmap.FeatureDescriptorsFloat(pycolmap.FeatureExtractorType.SIFT, training)
        )
    tree = work / "vocab_tree.bin"
    index.write(str(tree))

    # The generator retrieves among every image of the database.db, queries included: ask for
    # enough images that 5 database ones remain after dropping the queries.
    pairing = pycolmap.VocabTreePairingOptions()
    pairing.vocab_tree_path = str(tree)
    pairing.num_images = 5 + len(queries)
    pairing.num_threads = 1
    database = pycolmap.Database.open(str(db_path))
    try:
        with Clock() as one:
            pycolmap.VocabTreePairGenerator(pairing, database, [ids[queries[0]]]).all_pairs()
        with Clock() as every:
            pairs = pycolmap.VocabTreePairGenerator(
                pairing, database, [ids[q] for q in queries]
            ).all_pairs()
    finally:
        database.close()
    name_of = {v: k for k, v in ids.items()}
    query_set = set(queries)
    ranking: dict[str, list[str]] = {q: [] for q in queries}
    for a, b in pairs:
        qa, qb = name_of[int(a)], name_of[int(b)]
        if qa in query_set and qb not in query_set:
            ranking[qa].append(qb)
        elif qb in query_set and qa not in query_set:
            ranking[qb].append(qa)
    per_query = (every.wall - one.wall) / max(1, len(queries) - 1)
    return {q: r[:5] for q, r in ranking.items()}, build.wall, per_query


def recall(ranking: dict[str, list[str]], relevant: dict[str, set[str]], k: int) -> tuple[int, int]:
    judged = [q for q in relevant if relevant[q]]
    hits = sum(1 for q in judged if set(ranking.get(q, [])[:k]) & relevant[q])
    return hits, len(judged)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--datasets", type=Path, default=ROOT.parent / "shared" / "datasets")
    parser.add_argument("--work", type=Path, default=ROOT / ".cache" / "bench" / "localize")
    parser.add_argument("--vocab-size", type=int, default=10000)
    parser.add_argument("--colmap-words", type=int, default=1024)
    parser.add_argument("--max-features", type=int, default=4096)
    parser.add_argument("--max-size", type=int, default=1024)
    parser.add_argument(
        "--no-colmap",
        action="store_true",
        help="timings only: skip the recall comparison (COLMAP matching + tree)",
    )
    args = parser.parse_args(argv)
    work = args.work
    work.mkdir(parents=True, exist_ok=True)
    config = IndexConfig(
        vocab_size=args.vocab_size, max_features=args.max_features, max_size=args.max_size
    )
    folders, queries = split(args.datasets, work)
    db_images = [(place, p) for place, folder in folders.items() for p in list_images(folder)]

    # 1. SIFT extraction alone, then the whole index build, on the same photos.
    with Clock() as extraction, single_threaded():
        db_features = [
            image_features(
                p,
                name=str(p),
                max_size=config.max_size,
                max_features=config.max_features,
                max_pixels=config.max_pixels,
            )
            for _, p in db_images
        ]
    out = work / "db_places"
    shutil.rmtree(out, ignore_errors=True)
    with Clock() as indexing:
        build_database(list(folders.values()), out, config=config)
    places = LocalizationDatabase.open(out)

    # 2. Place recognition per query (one warm-up query first).
    localizer = Localizer(places)
    localizer.localize(queries[0][1])
    place_results, place_cpu = [], []
    for place, path in queries:
        with Clock() as c:
            result = localizer.localize(path)
        place_results.append((place, result))
        place_cpu.append(c.cpu * 1000)
    correct = sum(1 for place, r in place_results if r["location"] == place)
    wrong = sum(1 for place, r in place_results if r["location"] not in (None, place))

    # 3. With pose: lund_door + fountain with pycolmap models of their database photos.
    from tests.sfm_cache import colmap_model

    models = {
        s: colmap_model(
            args.datasets, work / "sfm", s, image_names=[p.name for p in list_images(folders[s])]
        )
        for s in WITH_MODEL
    }
    pose_out = work / "db_pose"
    shutil.rmtree(pose_out, ignore_errors=True)
    build_database(
        [folders[s] for s in WITH_MODEL],
        pose_out,
        model_paths=[models[s] for s in WITH_MODEL],
        config=config,
    )
    pose_localizer = Localizer(LocalizationDatabase.open(pose_out))
    pose_queries = [(p, q) for p, q in queries if p in WITH_MODEL]
    pose_localizer.localize(pose_queries[0][1])
    pose_results, pose_cpu = [], []
    for _, path in pose_queries:
        with Clock() as c:
            pose_results.append(pose_localizer.localize(path))
        pose_cpu.append(c.cpu * 1000)
    registered = sum(1 for r in pose_results if r["pose"] is not None)

    # 4. Retrieval recall: ours and COLMAP's vocabulary tree on the same descriptors.
    query_features = [
        image_features(
            p,
            name=str(p),
            max_size=config.max_size,
            max_features=config.max_features,
            max_pixels=config.max_pixels,
        )
        for _, p in queries
    ]
    db_names = [f"{place}/{p.name}" for place, p in db_images]
    query_names = [f"{place}/query/{p.name}" for place, p in queries]
    ours = {}
    with single_threaded():
        for name, features in zip(query_names, query_features, strict=True):
            words, _ = places.vocabulary.assign(descriptors_unit(features.descriptors))
            scores = localizer.inverted_file.score(words)
            ours[name] = [places.image_names[i] for i in np.argsort(-scores, kind="stable")[:5]]
    if args.no_colmap:
        relevant = {name: set() for name in query_names}
        colmap_top, colmap_build_s, colmap_query_s = {}, float("nan"), float("nan")
    else:
        relevant, colmap_top, colmap_build_s, colmap_query_s = compare_with_colmap(
            work, db_names, query_names, db_features, query_features, args.colmap_words
        )
    _print_table(locals())
    return 0


def compare_with_colmap(work, db_names, query_names, db_features, query_features, words):
    colmap_db = work / "colmap.db"
    ids = colmap_database(
        colmap_db, list(zip(db_names + query_names, db_features + query_features, strict=True))
    )
    relevant = verified_pairs(colmap_db, work, ids, query_names, db_names)
    colmap_top, colmap_build_s, colmap_query_s = colmap_ranking(
        colmap_db, work, ids, query_names, db_names, db_features, words
    )
    return relevant, colmap_top, colmap_build_s, colmap_query_s


def _print_table(v: dict) -> None:
    args, config, places, queries, db_images = (
        v[k] for k in ("args", "config", "places", "queries", "db_images")
    )
    extraction, indexing, place_results, place_cpu = (
        v[k] for k in ("extraction", "indexing", "place_results", "place_cpu")
    )
    correct, wrong, pose_results, pose_cpu, registered = (
        v[k] for k in ("correct", "wrong", "pose_results", "pose_cpu", "registered")
    )
    ours, relevant, colmap_top, colmap_build_s, colmap_query_s = (
        v[k] for k in ("ours", "relevant", "colmap_top", "colmap_build_s", "colmap_query_s")
    )

    def timing(results, key):
        values = [r["timing_ms"][key] for r in results]
        return f"{pct(values, 50):.0f} / {pct(values, 90):.0f}"

    place_only = [r for _, r in place_results]
    r1, n = recall(ours, relevant, 1)
    r5, _ = recall(ours, relevant, 5)
    c1, _ = recall(colmap_top, relevant, 1)
    c5, _ = recall(colmap_top, relevant, 5)
    n_db = len(db_images)
    rows = [
        (
            "index build per image (s)",
            f"{indexing.wall / n_db:.3f} (CPU {indexing.cpu / n_db:.3f})",
        ),
        (
            "SIFT extraction alone per image (s)",
            f"{extraction.wall / n_db:.3f} (CPU {extraction.cpu / n_db:.3f})",
        ),
        (
            "index build / extraction alone (target <= 1.5)",
            f"{indexing.wall / extraction.wall:.2f} (CPU {indexing.cpu / extraction.cpu:.2f})",
        ),
        (
            "place recognition: correct / wrong / not localized",
            f"{correct} / {wrong} / {len(queries) - correct - wrong} of {len(queries)}",
        ),
        ("place query ms, features (median / p90)", timing(place_only, "features")),
        ("place query ms, retrieval", timing(place_only, "retrieval")),
        ("place query ms, verification", timing(place_only, "verification")),
        (
            "place query ms, total (target median <= 500)",
            f"{timing(place_only, 'total')} (CPU median {pct(place_cpu, 50):.0f})",
        ),
        ("pose queries registered", f"{registered} of {len(pose_results)}"),
        ("pose query ms, pose stage", timing(pose_results, "pose")),
        (
            "pose query ms, total (target median <= 800)",
            f"{timing(pose_results, 'total')} (CPU median {pct(pose_cpu, 50):.0f})",
        ),
        ("retrieval recall@1 / @5, slimloc tf-idf", f"{r1}/{n} / {r5}/{n}"),
        ("retrieval recall@1 / @5, COLMAP vocab tree", f"{c1}/{n} / {c5}/{n}"),
        (
            "retrieval ms per query: slimloc / COLMAP",
            f"{pct([r['timing_ms']['retrieval'] for r in place_only], 50):.0f} / "
            f"{colmap_query_s * 1000:.0f}",
        ),
        (
            "vocabulary training s: slimloc / COLMAP",
            f"{places.manifest['created']['timings']['vocabulary_s']:.1f} / {colmap_build_s:.1f}",
        ),
    ]
    print(
        f"Run {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC on {machine()} "
        f"(load average {os.getloadavg()[0]:.1f}); {versions()}."
    )
    print(
        f"Inputs: {', '.join(SETS)}: {n_db} database photos, {len(queries)} queries (every "
        f"fourth photo); max side {config.max_size} px, {config.max_features} SIFT, "
        f"{places.vocabulary.size} words (COLMAP tree: {args.colmap_words} words); recall "
        f"against pairs with >= {MIN_VERIFIED_INLIERS} COLMAP-verified inliers "
        f"({n} queries have one).\n"
    )
    print("| measure | value |\n|---|---|")
    for name, value in rows:
        print(f"| {name} | {value} |")


if __name__ == "__main__":
    sys.exit(main())
