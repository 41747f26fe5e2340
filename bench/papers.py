"""Both papers' experiments, reproduced through slimloc's own pipeline on the shared photo sets.

    .venv/bin/python bench/papers.py            # full grid, writes docs/benchmarks.md + figures
    .venv/bin/python bench/papers.py --quick    # reduced grid (CI), writes only bench/out/

Pipeline, the same code the CLI and the service run: pycolmap SfM of each place (cached, the
models the tests use) -> the model without the held-out photos (Havlena Sec. 3.4) -> one
database of all places with their models (``build_database``) -> keyframes
(``select_keyframes`` on the database's tf-idf similarity graph) or points (``min_point_cover``
on its visibility matrix) -> ``write_subset`` -> ``evaluate_queries`` on the held-out photos.

Experiments:

- Havlena Fig. 5: DS and CDS sizes for greedy, ILP and exact over three similarity thresholds
  and cover numbers 1-3 (the connectors added are "Con").
- Havlena Tables 1-2: held-out photos of every place localized against each reduced database:
  right place / wrong place / none (retrieval + homography, Sec. 3.2) and registered poses
  (>= 12 inliers) against the reduced submodel, next to the full database.
- Havlena Table 3: run times of greedy and ILP per setting.
- Park Tables 1-2: points kept against registered queries, greedy and ILP, unit and visibility
  weights, three values of b.
- Storage per image and per point (Havlena Sec. 3.2-3.3).

The split of photos into database and queries is fixed by ``--seed`` and printed.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as dt
import hashlib
import json
import os
import platform
import re
import shutil
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from app.core.atomic import write_text_atomic  # noqa: E402
from app.core.database import IndexConfig, LocalizationDatabase, build_database  # noqa: E402
from app.core.evaluation import evaluate_queries, extract_query_features  # noqa: E402
from app.core.localize import Localizer  # noqa: E402
from app.core.report import markdown_table  # noqa: E402

PLACES = (
    "lund_door",
    "sacre_coeur",
    "sceaux_castle",
    "strecha_castle_P30",
    "strecha_fountain_P11",
)
QUICK_PLACES = ("lund_door", "sacre_coeur")
QUERY_FRACTION = 0.25
SECTION = "## Papers' experiments (bench/papers.py)"
SHARED = REPO.parent / "shared" / "datasets"
CACHE = REPO / ".cache" / "tests"
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")


@dataclasses.dataclass(frozen=True)
class Grid:
    places: tuple[str, ...]
    thresholds: tuple[str, ...]  # names understood by similarity_thresholds()
    cover_numbers: tuple[int, ...]
    keyframe_methods: tuple[str, ...]  # for sizes and run times (Fig. 5, Table 3)
    evaluated_methods: tuple[str, ...]  # for Tables 1-2
    min_points: tuple[int, ...]
    point_methods: tuple[str, ...]
    point_weights: tuple[str, ...]
    time_limit: float
    synthetic_images: int | None = None  # Fig. 5 / Table 3 at scale on bench/street_scene.py
    synthetic_min_shared: tuple[int, ...] = (30, 60, 120)
    # The keyframes' image graph: the paper's tf-idf similarity, and the SfM model's co-visibility.
    graphs: tuple[str, ...] = ("tfidf", "covisibility")


FULL = Grid(
    places=PLACES,
    thresholds=("q10", "q25", "q50"),
    cover_numbers=(1, 2, 3),
    keyframe_methods=("greedy", "ilp", "exact"),
    evaluated_methods=("greedy", "ilp"),
    min_points=(50, 200, 800),
    point_methods=("greedy", "ilp"),
    point_weights=("uniform", "visibility"),
    time_limit=60.0,
    synthetic_images=1500,
)
QUICK = Grid(
    places=QUICK_PLACES,
    thresholds=("q25",),
    cover_numbers=(1, 2),
    keyframe_methods=("greedy", "ilp", "exact"),
    evaluated_methods=("greedy", "ilp"),
    min_points=(200,),
    point_methods=("greedy", "ilp"),
    point_weights=("uniform", "visibility"),
    time_limit=20.0,
)


def log(message: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


# ------------------------------------------------------------------------------------- inputs


def place_images(place: str) -> list[str]:
    folder = SHARED / place / "images"
    return sorted(p.name for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)


def split_places(places: tuple[str, ...], seed: int) -> dict[str, dict[str, list[str]]]:
    """Per place: ``{"database": [...], "queries": [...]}``, a quarter held out (at least 2),
    drawn by ``numpy.random.default_rng(seed)`` in the order of ``PLACES``."""
    rng = np.random.default_rng(seed)
    split = {}
    for place in PLACES:
        names = place_images(place)
        count = max(2, int(round(QUERY_FRACTION * len(names))))
        held_out = sorted(rng.choice(names, size=count, replace=False).tolist())
        if place in places:
            split[place] = {
                "database": [n for n in names if n not in held_out],
                "queries": held_out,
            }
    return split


def _link_photos(folder: Path, place: str, names: list[str]) -> Path:
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    for name in names:
        (folder / name).symlink_to(SHARED / place / "images" / name)
    return folder


def _key(payload: object) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[
        :12
    ]


def database_model(place: str, work: Path, keep_names: list[str]) -> tuple[Path, Path]:
    """(model dir without the held-out photos, full model dir) for ``place``.

    The pycolmap model of all of the place's photos (``tests/sfm_cache.colmap_model``, shared
    with the tests' cache) minus the held-out cameras and the points they leave with fewer than
    two observations (Havlena Sec. 3.4); its ``database.db`` is linked beside it so the
    database uses the model's own keypoints and descriptors."""
    from app.core.sfm_io import read_model, submodel, write_colmap_model
    from tests.sfm_cache import colmap_model

    full = colmap_model(SHARED, CACHE, place)
    target = work / "models" / f"{place}-{_key([full.name, keep_names])}"
    if not (target / "points3D.bin").is_file():
        model = read_model(full)
        keep = [i for i, image in model.images.items() if image.name in set(keep_names)]
        if target.exists():
            shutil.rmtree(target)
        write_colmap_model(submodel(model, keep), target)
        (target / "database.db").symlink_to(full / "database.db")
    return target, full


class _NamedImages:
    """A posed model seen through other image names (``place/file``, as the database names
    them), so a ground truth of one place matches a database of several places exactly."""

    def __init__(self, model, prefix: str):
        self.images = {
            image_id: dataclasses.replace(image, name=f"{prefix}/{image.name}")
            for image_id, image in model.images.items()
        }


# ---------------------------------------------------------------------------------- databases


def build_full_database(split: dict, work: Path, config: IndexConfig) -> tuple[Path, dict]:
    """The database of every place's database photos with their models; cached by inputs."""
    folders, models, fulls = [], [], {}
    for place, parts in split.items():
        folders.append(_link_photos(work / "photos" / "database" / place, place, parts["database"]))
        model_dir, full = database_model(place, work, parts["database"])
        models.append(model_dir)
        fulls[place] = full
    target = work / "databases" / f"full-{_key([split, dataclasses.asdict(config), models])}"
    if not (target / "manifest.json").is_file():
        log(
            f"indexing {sum(len(p['database']) for p in split.values())} photos of "
            f"{len(split)} places"
        )
        started = time.perf_counter()
        build_database(folders, target, model_paths=models, config=config)
        log(f"index built in {time.perf_counter() - started:.0f} s")
    return target, fulls


def subset_database(
    database: LocalizationDatabase, work: Path, *, keep_images=None, keep_point_ids=None
) -> Path:
    """``write_subset`` cached by what it keeps (identical selections are evaluated once)."""
    payload = {
        "parent": database.path.name,
        "images": sorted(keep_images) if keep_images is not None else None,
        "points": _key(sorted(int(p) for p in keep_point_ids))
        if keep_point_ids is not None
        else None,
    }
    target = work / "databases" / f"subset-{_key(payload)}"
    if not (target / "manifest.json").is_file():
        database.write_subset(
            target,
            keep_images=keep_images,
            keep_point_ids=keep_point_ids,
            provenance={"bench": "papers.py"},
        )
    return target


@dataclasses.dataclass
class _PosedImage:
    name: str
    qvec: np.ndarray
    tvec: np.ndarray


class _PosedImages:
    def __init__(self, images: dict[int, _PosedImage]):
        self.images = images


def _strecha_ground_truth(place: str) -> _PosedImages:
    """Strecha et al.'s calibrated cameras: rows 5-7 R, row 8 centre C, x ~ K R^T (X - C),
    so cam_from_world is (R^T, -R^T C); in metres."""
    from scipy.spatial.transform import Rotation

    images = {}
    for index, path in enumerate(sorted((SHARED / place / "gt_dense_cameras").glob("*.camera"))):
        rows = np.loadtxt(path, max_rows=8)
        rotation, centre = rows[4:7].T, rows[7]
        x, y, z, w = Rotation.from_matrix(rotation).as_quat()
        name = path.name.removesuffix(".camera")
        images[index + 1] = _PosedImage(
            f"{place}/{name}", np.array([w, x, y, z]), -rotation @ centre
        )
    return _PosedImages(images)


def independent_truths(places) -> dict[str, object]:
    """Ground truths not made by our SfM: lund_door's gtsfm COLMAP model, Strecha's cameras."""
    from app.core.sfm_io import read_model

    truths: dict[str, object] = {}
    for place in places:
        if place == "lund_door":
            truths[place] = _NamedImages(read_model(SHARED / place / "colmap_ground_truth"), place)
        elif (SHARED / place / "gt_dense_cameras").is_dir():
            truths[place] = _strecha_ground_truth(place)
    return truths


class QuerySet:
    """The held-out photos with their places and ground truths; features extracted once."""

    def __init__(self, split: dict, work: Path, fulls: dict[str, Path], localizer: Localizer):
        from app.core.sfm_io import read_model

        self.paths, self.expected, self.place_of = [], [], []
        for place, parts in split.items():
            folder = _link_photos(work / "photos" / "queries" / place, place, parts["queries"])
            for name in parts["queries"]:
                self.paths.append(folder / name)
                self.expected.append(place)
        log(f"extracting features of {len(self.paths)} query photos")
        self.features = extract_query_features(localizer, self.paths)
        self.truths = {place: _NamedImages(read_model(fulls[place]), place) for place in split}
        self.reference = localizer.database.model
        self.independent = independent_truths(split)

    def evaluate(self, database_dir: Path) -> dict:
        """Evaluation of every query, per place against that place's ground truth, merged.

        The frame is fixed by the full database's model (``self.reference``): a reduced model
        lives in the same frame, and may keep too few cameras of a place to align on its own."""
        from app.core.errors import InputError
        from app.core.evaluation import compare_with_ground_truth, summarize

        database = LocalizationDatabase.open(database_dir)
        localizer = Localizer(database)
        per_query, alignments, independent = [], {}, {}
        for place, truth in self.truths.items():
            rows = [i for i, e in enumerate(self.expected) if e == place]
            result = evaluate_queries(
                localizer,
                [self.paths[i] for i in rows],
                expected_locations=[place] * len(rows),
                ground_truth=truth,
                reference=self.reference,
                query_features=[self.features[i] for i in rows],
            )
            per_query += result["per_query"]
            alignments[place] = result["alignment"]
            if place in self.independent:
                try:
                    independent[place] = compare_with_ground_truth(
                        result["per_query"], self.independent[place], reference=self.reference
                    )
                except InputError as error:
                    independent[place] = {"error": error.message}
        summary = summarize(per_query)
        summary["independent"] = independent
        summary["alignment"] = alignments
        summary["stats"] = database.stats()
        return summary


def _row_counts(result: dict) -> dict:
    keys = ("queries", "correctly_localized", "wrongly_localized", "not_localized", "registered")
    out = {k: result[k] for k in keys}
    out["position_error"] = result["position_error"]
    out["rotation_error_deg"] = result["rotation_error_deg"]
    out["images"] = result["stats"]["images"]
    out["points"] = result["stats"]["points"]
    out["bytes"] = result["stats"]["bytes"]
    out["time_ms"] = result["timing_ms"].get("total") or {}
    by_place: dict[str, list[int]] = {}
    for query in result["per_query"]:
        counts = by_place.setdefault(query["expected_location"], [0, 0])
        counts[0] += query["outcome"] == "correct"
        counts[1] += 1
    out["correct_by_place"] = by_place
    out["independent"] = result.get("independent") or {}
    out["failed_queries"] = [
        f"{q['expected_location']}/{q['image']}"
        for q in result["per_query"]
        if q["outcome"] != "correct"
    ]
    return out


# -------------------------------------------------------------------------------- experiments


def place_graph(database: LocalizationDatabase, kind: str):
    """The image graph of each place on its own (edges between places dropped): as in Havlena
    Sec. 3.2, the database is the union of the keyframe sets of each place's own graph.
    ``kind``: "tfidf" (the paper's similarity) or "covisibility" (shared points of the model)."""
    if kind == "covisibility":
        return database.covisibility_graph()
    return database.similarity_graph()


def similarity_thresholds(graph, *, integer: bool = False) -> dict[str, float]:
    """Three similarity thresholds for the keyframe grid: the 10 %, 25 % and 50 % quantiles of
    the edge weights within places (ever sparser graphs, more keyframes, more uncoverable images).

    The paper's 0.075 / 0.1 / 0.15 are tf-idf scores of a 200k-word SURF vocabulary on
    thousands of photos; ours live on another scale, so fixed values would not transfer.
    ``integer`` rounds to whole numbers (co-visibility weights count shared points)."""
    import scipy.sparse as sp

    values = sp.triu(graph.adjacency, k=1).data
    quantiles = np.percentile(values, [10, 25, 50])
    rounded = [float(round(q)) if integer else round(float(q), 3) for q in quantiles]
    return dict(zip(("q10", "q25", "q50"), rounded, strict=True))


def keyframe_experiments(
    database: LocalizationDatabase, grid: Grid, work: Path, queries: QuerySet
) -> dict:
    """Fig. 5, Tables 1-3 of Havlena et al. on the database's similarity graph."""
    from app.core.graph import graph_from_similarity
    from app.core.keyframes import select_keyframes

    selections, evaluations = [], {}
    settings = []
    for kind in grid.graphs:
        stored = place_graph(database, kind)
        thresholds = similarity_thresholds(stored, integer=kind == "covisibility")
        settings += [(kind, stored, rule, thresholds[rule]) for rule in grid.thresholds]
    for kind, stored, rule, threshold in settings:
        graph = graph_from_similarity(stored.adjacency, stored.ids, threshold=threshold)
        for cover_number in grid.cover_numbers:
            for method in grid.keyframe_methods:
                selection = select_keyframes(
                    graph,
                    cover_number=cover_number,
                    method=method,
                    connect=True,
                    time_limit=grid.time_limit,
                )
                record = {
                    "graph": kind,
                    "rule": rule,
                    "threshold": threshold,
                    "edges": graph.num_edges,
                    "cover_number": cover_number,
                    "method": method,
                    "ds": len(selection.dominating_set),
                    "con": selection.size - len(selection.dominating_set),
                    "cds": selection.size,
                    "removed": len(selection.removed),
                    "lower_bound": selection.lower_bound,
                    "ds_lower_bound": selection.dominating_set_lower_bound,
                    "optimal": selection.optimal,
                    "status": selection.status,
                    "runtime_s": selection.runtime_s,
                    "ds_runtime_s": selection.timings_s.get(
                        "greedy" if method == "greedy" else "ilp", selection.runtime_s
                    ),
                    "selected": sorted(selection.selected),
                }
                selections.append(record)
                log(
                    f"{kind} t={threshold} CN{cover_number} {method}: DS {record['ds']} + Con "
                    f"{record['con']} = {record['cds']} ({selection.runtime_s:.2f} s)"
                )
                if method in grid.evaluated_methods:
                    subset = subset_database(database, work, keep_images=selection.selected)
                    if subset.name not in evaluations:
                        log(f"  evaluating {selection.size} keyframes")
                        evaluations[subset.name] = _row_counts(queries.evaluate(subset))
                    record["evaluation"] = subset.name
    return {"selections": selections, "evaluations": evaluations}


def synthetic_keyframes(grid: Grid) -> list[dict]:
    """Fig. 5 and Table 3 at a scale where greedy and ILP differ: the covisibility graph of a
    synthetic street scene (``bench/street_scene.py``), edges where two images share at least
    ``min_shared`` points (the "similarity threshold")."""
    from app.core.graph import covisibility_graph, graph_from_similarity
    from app.core.keyframes import select_keyframes
    from bench.street_scene import street_scene

    if not grid.synthetic_images:
        return []
    scene = street_scene(grid.synthetic_images, grid.synthetic_images * 130, seed=0)
    rows = []
    for min_shared in grid.synthetic_min_shared:
        adjacency = covisibility_graph(scene.visibility, min_shared=min_shared)
        graph = graph_from_similarity(
            adjacency, [str(i) for i in range(adjacency.shape[0])], threshold=None
        )
        for cover_number in grid.cover_numbers:
            for method in ("greedy", "ilp"):
                selection = select_keyframes(
                    graph,
                    cover_number=cover_number,
                    method=method,
                    connect=True,
                    time_limit=grid.time_limit,
                )
                rows.append(
                    {
                        "min_shared": min_shared,
                        "edges": graph.num_edges,
                        "cover_number": cover_number,
                        "method": method,
                        "ds": len(selection.dominating_set),
                        "con": selection.size - len(selection.dominating_set),
                        "cds": selection.size,
                        "removed": len(selection.removed),
                        "ds_optimal": selection.dominating_set_optimal,
                        "ds_lower_bound": selection.dominating_set_lower_bound,
                        "runtime_s": selection.runtime_s,
                    }
                )
                log(
                    f"synthetic shared>={min_shared} CN{cover_number} {method}: DS "
                    f"{rows[-1]['ds']} + Con {rows[-1]['con']} ({selection.runtime_s:.2f} s)"
                )
    return rows


def point_experiments(
    database: LocalizationDatabase, grid: Grid, work: Path, queries: QuerySet
) -> list[dict]:
    """Park et al. Tables 1-2: kept points against registered queries."""
    from app.core.pointcover import min_point_cover, visibility_matrix

    visibility, _ = visibility_matrix(database.model)
    point_ids = np.asarray(database.model.point_ids)
    rows = []
    for b in grid.min_points:
        for weights in grid.point_weights:
            for method in grid.point_methods:
                started = time.perf_counter()
                cover = min_point_cover(
                    visibility,
                    min_points=b,
                    method=method,
                    weights=weights,
                    time_limit=grid.time_limit,
                )
                runtime = time.perf_counter() - started
                kept = point_ids[np.asarray(cover.selected, dtype=np.int64)]
                subset = subset_database(database, work, keep_point_ids=kept.tolist())
                log(
                    f"b={b} {weights} {method}: {len(kept)} of {len(point_ids)} points "
                    f"({runtime:.2f} s); evaluating"
                )
                result = _row_counts(queries.evaluate(subset))
                summary = cover.to_dict(point_ids)
                rows.append(
                    {
                        "min_points": b,
                        "weights": weights,
                        "method": method,
                        "kept": int(len(kept)),
                        "model_points": int(len(point_ids)),
                        "runtime_s": runtime,
                        "optimal": summary.get("optimal"),
                        "lower_bound": summary.get("lower_bound"),
                        **{
                            k: result[k]
                            for k in (
                                "registered",
                                "queries",
                                "position_error",
                                "rotation_error_deg",
                                "bytes",
                            )
                        },
                    }
                )
    return rows


def storage(database_dir: Path) -> dict:
    """Bytes on disk per component of the full database (Havlena Sec. 3.2-3.3)."""
    database = LocalizationDatabase.open(database_dir)
    sizes = {}
    for path in database_dir.rglob("*"):
        if path.is_file():
            part = path.relative_to(database_dir).parts[0]
            sizes[part] = sizes.get(part, 0) + path.stat().st_size
    stats = database.stats()
    images, points = stats["images"], max(1, stats["points"])
    model_bytes = sizes.get("model", 0) + sizes.get("points.npz", 0)
    colmap_bytes = sizes.get("model", 0)
    descriptor_bytes = sizes.get("points.npz", 0)
    return {
        "files": sizes,
        "images": images,
        "points": stats["points"],
        "features": stats["features"],
        "per_image": {
            "tfidf": sizes.get("tfidf.npz", 0) / images,
            "features": sizes.get("features.npz", 0) / images,
            "model": model_bytes / images,
            "graph": sizes.get("graph.npz", 0) / images,
        },
        "per_point": {
            "model": model_bytes / points,
            "colmap": colmap_bytes / points,
            "descriptors": descriptor_bytes / points,
        },
        "vocabulary": sizes.get("vocabulary.npz", 0),
        "total": sum(sizes.values()),
    }


# ------------------------------------------------------------------------------------ report


def machine() -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import cv2
    import highspy
    import pycolmap
    import scipy

    try:
        highs_version = highspy.Highs().version()
    except Exception:  # noqa: BLE001 - only for the report header
        highs_version = "?"
    return {
        "date": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "nproc": os.cpu_count(),
        "cpu": cpu,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "highs": highs_version,
        "pycolmap": pycolmap.__version__,
        "opencv": cv2.__version__,
    }


_GRAPH_SHORT = {"tfidf": "tf-idf", "covisibility": "covis"}


def _setting(selection: dict) -> tuple[str, str]:
    """The graph and threshold rule a keyframe selection was made with."""
    return selection["graph"], selection["rule"]


def _threshold(selection: dict) -> str:
    value = selection["threshold"]
    shown = f"{value:.0f}" if selection["graph"] == "covisibility" else f"{value}"
    return f"{shown} ({selection['rule']})"


def _short(place: str) -> str:
    return place.split("_")[0] if not place.startswith("strecha") else place.split("_")[1]


def _per_place(evaluation: dict, split: dict) -> str | None:
    counts = evaluation.get("correct_by_place")
    if not counts:
        return None
    return " ".join(f"{counts[p][0]}/{counts[p][1]}" if p in counts else "–" for p in split)


def _err(stats: dict | None) -> str | None:
    if not stats:
        return None
    return f"{stats['median']:.3f} ({stats['q1']:.3f}–{stats['q3']:.3f})"


def _ilp_evidence(results: dict) -> str:
    pairs = []
    for rows, key in (
        (results["keyframes"]["selections"], "rule"),
        (results.get("synthetic") or [], "min_shared"),
    ):
        for i in (r for r in rows if r["method"] == "ilp"):
            g = next(
                r
                for r in rows
                if r["method"] == "greedy"
                and r[key] == i[key]
                and r.get("graph") == i.get("graph")
                and r["cover_number"] == i["cover_number"]
            )
            pairs.append((key, i["ds"], g["ds"]))
    real = [(i, g) for key, i, g in pairs if key == "rule"]
    text = (
        f"{len(pairs)} settings; photos: ILP DS smaller in "
        f"{sum(i < g for i, g in real)} of {len(real)}, equal otherwise"
    )
    synthetic = [i / g for key, i, g in pairs if key == "min_shared"]
    if synthetic:
        text += (
            f"; synthetic: ILP DS {100 * (1 - max(synthetic)):.0f}-"
            f"{100 * (1 - min(synthetic)):.0f} % smaller"
        )
    return text


def targets(results: dict) -> list[tuple[str, bool, str]]:
    """The issue's three targets, each with whether it is met and the evidence."""
    out = []
    selections = results["keyframes"]["selections"]
    worse = [
        ("synthetic", r["min_shared"], r["cover_number"], r["ds"], g["ds"])
        for r in results.get("synthetic") or []
        if r["method"] == "ilp"
        for g in results["synthetic"]
        if g["method"] == "greedy"
        and g["min_shared"] == r["min_shared"]
        and g["cover_number"] == r["cover_number"]
        and r["ds"] > g["ds"]
    ] + [
        (s["graph"], s["rule"], s["cover_number"], s["cds"], g["cds"])
        for s in selections
        if s["method"] == "ilp"
        for g in selections
        if g["method"] == "greedy"
        and _setting(g) == _setting(s)
        and g["cover_number"] == s["cover_number"]
        and s["ds"] > g["ds"]
    ]
    out.append(
        (
            "ILP keyframe set (DS) no larger than greedy's at every cover number",
            not worse,
            _ilp_evidence(results) if not worse else f"violated: {worse}",
        )
    )
    full = results["full"]
    evaluations = results["keyframes"]["evaluations"]
    needed = 0.95 * full["correctly_localized"]
    met_any, evidence_by_graph = False, []
    for graph in dict.fromkeys(s["graph"] for s in selections):
        half = [
            (s, evaluations[s["evaluation"]])
            for s in selections
            if s["graph"] == graph
            and "evaluation" in s
            and s["cds"] <= results["database_images"] / 2
        ]
        keeps = [(s, e) for s, e in half if e["correctly_localized"] >= needed]
        met_any = met_any or bool(keeps)

        def described(s: dict, e: dict) -> str:
            share = 100 * e["correctly_localized"] / max(1, full["correctly_localized"])
            return (
                f"{s['method']} t={_threshold(s)} CN{s['cover_number']}, {s['cds']} of "
                f"{results['database_images']} images, {e['correctly_localized']} vs "
                f"{full['correctly_localized']} correct ({share:.0f} %)"
            )

        if keeps:
            best = min(keeps, key=lambda item: (item[0]["cds"], -item[1]["correctly_localized"]))
            evidence_by_graph.append(
                f"{graph} graph: met in {len(keeps)} of {len(half)} settings with at most half "
                f"the images; smallest: {described(*best)}"
            )
        elif half:
            best = max(half, key=lambda item: (item[1]["correctly_localized"], -item[0]["cds"]))
            evidence_by_graph.append(
                f"{graph} graph: not met in any of {len(half)} settings with at most half the "
                f"images; best: {described(*best)}"
            )
        else:
            evidence_by_graph.append(f"{graph} graph: no setting kept at most half the images")
    out.append(
        (
            "a database with at most half the images keeps >= 95% of correct places",
            met_any,
            "; ".join(evidence_by_graph),
        )
    )
    points = results["points"]
    quarter = [r for r in points if r["kept"] <= 0.25 * r["model_points"]]
    good = [r for r in quarter if r["registered"] >= 0.9 * full["registered"]]
    if good:
        r = min(good, key=lambda row: row["kept"])
        evidence = (
            f"{r['method']} {r['weights']} b={r['min_points']}: {r['kept']} of "
            f"{r['model_points']} points, {r['registered']} vs {full['registered']} "
            "registered"
        )
    elif quarter:
        r = max(quarter, key=lambda row: row["registered"])
        evidence = (
            f"best at <= 25% points: {r['method']} {r['weights']} b={r['min_points']} "
            f"{r['registered']} vs {full['registered']} registered"
        )
    else:
        evidence = "no setting kept at most a quarter of the points"
    out.append(
        (
            "point-reduced models keep >= 90% of registrations at <= 25% of the points",
            bool(good),
            evidence,
        )
    )
    return out


def _park_comparison(rows: list[dict]) -> str | None:
    """Park et al. report the ILP registering more queries than greedy at a comparable size;
    say whether that holds here, from the numbers."""
    pairs = []
    for r in rows:
        if r["method"] != "ilp":
            continue
        g = next(
            (
                x
                for x in rows
                if x["method"] == "greedy"
                and x["weights"] == r["weights"]
                and x["min_points"] == r["min_points"]
            ),
            None,
        )
        if g is not None:
            pairs.append((r, g))
    if not pairs:
        return None
    fewer = [100 * (1 - r["kept"] / g["kept"]) for r, g in pairs if g["kept"]]
    more = sum(r["registered"] > g["registered"] for r, g in pairs)
    less = sum(r["registered"] < g["registered"] for r, g in pairs)
    return (
        f"Park et al. find the ILP registering more queries than greedy; here the ILP keeps "
        f"{min(fewer):.0f}-{max(fewer):.0f} % fewer points than greedy at the same b and "
        f"registers more in {more}, fewer in {less} and as many in {len(pairs) - more - less} "
        f"of {len(pairs)} settings (one query is {100 / max(1, pairs[0][0]['queries']):.0f} %): "
        "with hard constraints both methods meet the same per-image quota, and the ILP's "
        "smaller set has no spare points."
    )


def render_markdown(results: dict) -> str:
    m = results["machine"]
    q = results["queries_total"]
    lines = [SECTION, ""]
    lines.append(
        f"Run {m['date']} on {m['nproc']} x {m['cpu']}; Python {m['python']}, numpy "
        f"{m['numpy']}, scipy {m['scipy']}, HiGHS {m['highs']}, pycolmap {m['pycolmap']}, "
        f"OpenCV {m['opencv']}. Command: `{results['command']}` ({results['elapsed_s']:.0f} s)."
    )
    lines.append("")
    lines.append(
        f"**Inputs.** Places: {', '.join(results['split'])}. Split by "
        f"`numpy.random.default_rng({results['seed']})`, a quarter of each place's photos held "
        f"out as queries ({q} queries, {results['database_images']} database photos):"
    )
    lines.append("")
    lines.append(
        markdown_table(
            ["place", "database photos", "held-out queries"],
            [[p, len(s["database"]), ", ".join(s["queries"])] for p, s in results["split"].items()],
        )
    )
    cfg = results["config"]
    lines.append(
        f"Index: OpenCV SIFT, max side {cfg['max_size']} px, {cfg['max_features']} features, "
        f"{cfg['vocab_size']}-word vocabulary trained on the database photos only; each place's "
        "pycolmap model without its held-out photos (Havlena Sec. 3.4). Queries: top 5 by "
        "tf-idf, homography RANSAC 4 px, >= 100 inliers and ratio > 10 % (Sec. 3.2); pose by "
        "2D-3D matching (Park Eq. (6)) and P3P RANSAC, registered with >= 12 inliers. Pose "
        "errors are against each place's pycolmap model of all its photos (the Dubrovnik "
        "protocol: reference poses from SfM, Li et al.), in that model's units."
    )
    lines.append("")
    lines.append("**Targets.**")
    lines.append("")
    for name, met, evidence in results["targets"]:
        lines.append(f"- {'met' if met else 'NOT met'}: {name} ({evidence}).")
    lines.append("")

    # Fig. 5 and Table 3
    sel = results["keyframes"]["selections"]
    lines += ["### Havlena Fig. 5: DS and CDS sizes", ""]
    lines.append(
        "Each place's graph is reduced on its own (edges between places dropped), as the "
        "paper's database is the union of each collection's CDS. Two graphs: `tfidf`, the "
        "paper's (Sec. 2.3: dot products of tf-idf vectors), and `covisibility`, the number of "
        "3D points two images share in the database's SfM model (the verified co-location the "
        "paper's proxy stands for; `--graph covisibility` of `slimloc reduce-images`). "
        "Threshold t: the 10 %, 25 % and 50 % quantiles (q10/q25/q50) of the graph's edge "
        "weights within places (similarities, or shared points); the paper's 0.075-0.15 are "
        "scores of a 200k-word SURF vocabulary. "
        "DS = dominating set, Con = connectors added, CDS = DS + Con (for exact, the minimum "
        "CDS need not contain the ILP's DS: Con is then CDS - DS); `removed` = images with "
        "fewer than CN neighbours (uncoverable, dropped as in the paper); bound = proven lower "
        "bound on the CDS."
    )
    lines.append("")
    methods = list(dict.fromkeys(s["method"] for s in sel))
    header = ["graph", "t", "CN", "edges", "removed"]
    for method in methods:
        header += [f"{method} DS", f"{method} Con", f"{method} CDS"]
    header += ["bound"]
    rows = []
    for key in dict.fromkeys((*_setting(s), s["cover_number"]) for s in sel):
        group = {s["method"]: s for s in sel if (*_setting(s), s["cover_number"]) == key}
        first = next(iter(group.values()))
        row = [key[0], _threshold(first), key[2], first["edges"], first["removed"]]
        for method in methods:
            s = group.get(method)
            row += [s["ds"], s["con"], s["cds"]] if s else [None] * 3
        row.append(max(s["lower_bound"] for s in group.values()))
        rows.append(row)
    lines.append(markdown_table(header, rows))
    lines.append("![Fig. 5](figures/papers_fig5_sizes.png)")
    lines.append("")
    lines += ["### Havlena Table 3: run times (s) of the dominating-set search", ""]
    header = ["graph", "t", "CN"] + [f"{method}" for method in methods]
    rows = []
    for key in dict.fromkeys((*_setting(s), s["cover_number"]) for s in sel):
        group = {s["method"]: s for s in sel if (*_setting(s), s["cover_number"]) == key}
        first = next(iter(group.values()))
        rows.append(
            [key[0], _threshold(first), key[2]]
            + [f"{group[m]['runtime_s']:.3f}" if m in group else None for m in methods]
        )
    lines.append(markdown_table(header, rows))
    lines.append(
        "Whole `select_keyframes` calls (pre-processing, DS, connectors; `exact` includes the "
        "exact CDS search). On graphs of a few dozen images every method takes milliseconds; "
        "the paper's Table 3 is for Dubrovnik's 6,044 images (see the keyframes benchmark for "
        "run times at that scale)."
    )
    lines.append("")

    synthetic = results.get("synthetic") or []
    if synthetic:
        lines += [
            f"### Fig. 5 and Table 3 at scale: synthetic street scene, "
            f"{results['synthetic_images']} images",
            "",
            "The covisibility graph of `bench/street_scene.py` (seed 0), an edge where two images "
            "share at least `shared` points; sizes and whole `select_keyframes` run times "
            "(HiGHS, 1 thread). DS bound = proven lower bound on the minimum dominating set.",
            "",
        ]
        header = [
            "shared",
            "CN",
            "edges",
            "greedy DS",
            "greedy Con",
            "ILP DS",
            "ILP Con",
            "DS bound",
            "ILP DS / greedy DS",
            "greedy s",
            "ILP s",
        ]
        rows = []
        for key in dict.fromkeys((r["min_shared"], r["cover_number"]) for r in synthetic):
            g = next(
                r
                for r in synthetic
                if (r["min_shared"], r["cover_number"]) == key and r["method"] == "greedy"
            )
            i = next(
                r
                for r in synthetic
                if (r["min_shared"], r["cover_number"]) == key and r["method"] == "ilp"
            )
            rows.append(
                [
                    key[0],
                    key[1],
                    g["edges"],
                    g["ds"],
                    g["con"],
                    i["ds"],
                    i["con"],
                    max(g["ds_lower_bound"], i["ds_lower_bound"]),
                    f"{i['ds'] / g['ds']:.3f}",
                    f"{g['runtime_s']:.2f}",
                    f"{i['runtime_s']:.2f}",
                ]
            )
        lines.append(markdown_table(header, rows))
        lines.append("![Fig. 5, synthetic](figures/papers_fig5_synthetic.png)")
        lines.append("")

    # Tables 1-2
    evaluations = results["keyframes"]["evaluations"]
    full = results["full"]
    lines += [f"### Havlena Tables 1-2: the {q} held-out photos against reduced databases", ""]
    header = [
        "graph",
        "t",
        "CN",
        "method",
        "images",
        "right place",
        "wrong place",
        "none",
        "registered",
        "position error median (q1–q3)",
        "right place per place (" + ", ".join(_short(p) for p in results["split"]) + ")",
    ]
    rows = [
        [
            "full database",
            "–",
            "–",
            "–",
            full["images"],
            full["correctly_localized"],
            full["wrongly_localized"],
            full["not_localized"],
            full["registered"],
            _err(full["position_error"]),
            _per_place(full, results["split"]),
        ]
    ]
    for s in sel:
        if "evaluation" not in s:
            continue
        e = evaluations[s["evaluation"]]
        rows.append(
            [
                s["graph"],
                _threshold(s),
                s["cover_number"],
                s["method"],
                e["images"],
                e["correctly_localized"],
                e["wrongly_localized"],
                e["not_localized"],
                e["registered"],
                _err(e["position_error"]),
                _per_place(e, results["split"]),
            ]
        )
    lines.append(markdown_table(header, rows))
    lines.append(
        "Queries the full database does not place right: "
        + (", ".join(full.get("failed_queries") or []) or "none")
        + ". Position errors are over the registered queries, in each place's SfM units."
    )
    lines.append("")
    lines.append("![Tables 1-2](figures/papers_tables12_registered.png)")
    lines.append("")
    truth_places = sorted(full.get("independent") or {})
    if truth_places:
        lines += ["### Pose accuracy against independent ground truth", ""]
        lines.append(
            "The same localizations as above, scored against ground truth not made by our SfM: "
            "lund_door's gtsfm COLMAP model (its own units; cameras ~1.3 apart) and Strecha et "
            "al.'s calibrated cameras (metres), after a similarity alignment on the database "
            "photos. Median (q1–q3) position error, median rotation error, [registered queries "
            "scored]. Havlena Sec. 3.4 reports a median of 0.9 m (quartiles 0.25 / 4.5 m) on "
            "Dubrovnik."
        )
        lines.append("")

        def cell(evaluation: dict, place: str) -> str | None:
            entry = (evaluation.get("independent") or {}).get(place)
            if not entry or "error" in entry or not entry.get("position_error"):
                return None
            p, r = entry["position_error"], entry["rotation_error_deg"]
            return (
                f"{p['median']:.3f} ({p['q1']:.3f}–{p['q3']:.3f}), {r['median']:.2f}° "
                f"[{entry['with_ground_truth']}]"
            )

        rows = [
            ["full database", "–", "–", "–", full["images"]]
            + [cell(full, place) for place in truth_places]
        ]
        for s in sel:
            if "evaluation" in s and s["method"] == "ilp":
                e = evaluations[s["evaluation"]]
                rows.append(
                    [s["graph"], _threshold(s), s["cover_number"], s["method"], e["images"]]
                    + [cell(e, place) for place in truth_places]
                )
        header = ["graph", "t", "CN", "method", "images", *truth_places]
        lines.append(markdown_table(header, rows))

    # Park
    points = results["points"]
    if points:
        lines += ["### Park Tables 1-2: points kept against registered queries", ""]
        lines.append(
            f"The merged model of all places ({points[0]['model_points']} points); b = points "
            "every database image must still see (hard constraints, Eq. (2)/(3)); `uniform` = "
            "unit cost (Eq. (2)), `visibility` = q_max - q_i (Eq. (3)). Full model: "
            f"{full['registered']} of {q} registered."
        )
        lines.append("")
        header = [
            "b",
            "weights",
            "method",
            "points kept",
            "% of model",
            "registered",
            "position error median (q1–q3)",
            "solve s",
            "optimal",
        ]
        rows = [
            [
                r["min_points"],
                r["weights"],
                r["method"],
                r["kept"],
                f"{100 * r['kept'] / r['model_points']:.1f}",
                r["registered"],
                _err(r["position_error"]),
                f"{r['runtime_s']:.2f}",
                r["optimal"],
            ]
            for r in points
        ]
        lines.append(markdown_table(header, rows))
        lines.append("![Park](figures/papers_park_points.png)")
        lines.append("")

    # Storage
    st = results["storage"]
    lines += ["### Storage (Havlena Sec. 3.2-3.3)", ""]
    lines.append(
        markdown_table(
            ["component", "ours", "paper"],
            [
                [
                    "tf-idf vector per image",
                    f"{st['per_image']['tfidf'] / 1e3:.1f} kB",
                    "≈ 70 kB (zipped)",
                ],
                [
                    "features per image (keypoints, RootSIFT, words)",
                    f"{st['per_image']['features'] / 1e3:.0f} kB",
                    "≈ 1 MB (SIFT, VisualSFM)",
                ],
                ["3D model per image", f"{st['per_image']['model'] / 1e3:.1f} kB", "≈ 30 kB"],
                ["3D model per point: all", f"{st['per_point']['model']:.0f} B", "–"],
                [
                    "– COLMAP binary (xyz, colour, track; images.bin with every keypoint)",
                    f"{st['per_point'].get('colmap', 0):.0f} B",
                    "–",
                ],
                [
                    "– descriptor mean + diagonal variance, float16 (Park Sec. 3.2)",
                    f"{st['per_point'].get('descriptors', 0):.0f} B",
                    "–",
                ],
                ["vocabulary", f"{st['vocabulary'] / 1e6:.2f} MB", "108 MB (200k words)"],
                [
                    "whole database",
                    f"{st['total'] / 1e6:.1f} MB ({st['images']} images, {st['points']} points)",
                    "–",
                ],
            ],
        )
    )
    lines.append(
        "We store every database feature (the paper re-extracts SURF from stored photos, "
        "≈ 500 kB per image); the model stores a float16 mean and variance descriptor per point "
        "(Park Sec. 3.2) besides COLMAP's binary tracks."
    )
    lines.append("")
    lines += ["### Where our numbers differ from the papers, and why", ""]
    lines += [f"- {note}" for note in results["notes"]]
    park = _park_comparison(results["points"])
    if park:
        lines.append(f"- {park}")
    lines.append("")
    return "\n".join(lines)


NOTES = [
    "Scale: 5 places of 10-30 photos (55 database photos) instead of 3 x ~1,000 Flickr "
    "photos and Dubrovnik's 6,044; on graphs this small greedy already finds the optimum "
    "(the ILP proves it), so the paper's ~5 % ILP advantage only shows on the synthetic "
    "1,500-image street scene.",
    "Features: OpenCV SIFT (RootSIFT for retrieval) at 1024 px instead of SURF at 3 Mpix; a "
    "two-level vocabulary of the size given above instead of 200k words, so tf-idf similarities "
    "are on another scale: thresholds are quantiles of our similarities, not 0.075-0.15.",
    "Pose: the paper builds a new VisualSFM model of each keyframe set and resumes it with each "
    "query; we keep the pycolmap model of the database photos and reduce it to the submodel the "
    "keyframes see (Sec. 3.4), then localize with P3P RANSAC against its points. Position "
    "errors are in each place's SfM units (lund_door's cameras are ~1.1 units apart), in Tables "
    "1-2 against that place's SfM of all its photos; the independent-ground-truth table scores "
    "the same poses against gtsfm's and Strecha's cameras.",
    "Queries: a quarter of each set, drawn at random, so held-out photos can come in runs of "
    "neighbouring views (strecha_castle_P30 0013-0018) whose nearest database photos a small "
    "keyframe set drops; with 19 queries one query is 5 %. The 95 % place-recognition target "
    "at half the images is judged on these few queries.",
    "Graph: on the paper's tf-idf graph the castle queries 0015/0016 are lost at every "
    "setting with at most half the images. Their nearest database photos (0012 and 0017, "
    "120-170 homography inliers) are dropped, and the keyframes that cover them in the tf-idf "
    "graph verify 0015/0016 with only 0-35 inliers: tf-idf links 0017 to 0001 (similarity "
    "0.38, courtyard walls with the same windows) although the two share no SfM point. The "
    "co-visibility graph links only images whose SfM tracks overlap, so an image's keyframes "
    "see the same structure. The paper settles for tf-idf because verifying every pair is "
    "costly (Sec. 2.3); an SfM model has already done that work.",
    "Wrong place: strecha_fountain_P11 and strecha_castle_P30 are both EPFL sets of similar "
    "stone walls; a fountain query verifies against a castle photo with ~100 homography "
    "inliers, just above the paper's threshold, in the full database too; its pose is then "
    "computed in the castle's model and scored against the fountain's cameras, which is the "
    "metres-off outlier in the fountain column of the independent-ground-truth table.",
    "Park: the merged pycolmap model of our places (~33k points) instead of Dubrovnik and Rome "
    "(millions); b is varied with hard constraints instead of lambda (b = 50 keeps ~1 % of the "
    "points), and greedy runs to its own stopping point rather than to the ILP's size.",
    "Storage: the model per image is far above the paper's ~30 kB because COLMAP's images.bin "
    "stores every keypoint of every image (not only triangulated ones) and each point carries a "
    "512 B float16 descriptor mean and variance for Park's Mahalanobis test (Eq. (6)); the "
    "tf-idf vectors are smaller (10k words, float32, sparse).",
]


def figures(results: dict, out_dir: Path) -> list[Path]:
    from app.core.plots import plot_grouped_bars, plot_registered_vs_size

    written = []
    sel = results["keyframes"]["selections"]
    groups = list(dict.fromkeys((*_setting(s), s["cover_number"]) for s in sel))
    labels = [f"{_GRAPH_SHORT[g]} {q} CN{c}" for g, q, c in groups]
    values = {}
    for method in dict.fromkeys(s["method"] for s in sel):
        for kind in ("ds", "cds"):
            values[f"{method} {kind.upper()}"] = [
                next(
                    (
                        s[kind]
                        for s in sel
                        if (*_setting(s), s["cover_number"]) == g and s["method"] == method
                    ),
                    0,
                )
                for g in groups
            ]
    written.append(
        plot_grouped_bars(
            labels,
            values,
            out_dir / "papers_fig5_sizes.png",
            ylabel="images",
            title="Havlena Fig. 5: DS and CDS sizes",
        )
    )
    synthetic = results.get("synthetic") or []
    if synthetic:
        groups = list(dict.fromkeys((r["min_shared"], r["cover_number"]) for r in synthetic))
        values = {
            f"{method} {kind.upper()}": [
                next(
                    r["ds"] if kind == "ds" else r["cds"]
                    for r in synthetic
                    if (r["min_shared"], r["cover_number"]) == g and r["method"] == method
                )
                for g in groups
            ]
            for method in ("greedy", "ilp")
            for kind in ("ds", "cds")
        }
        written.append(
            plot_grouped_bars(
                [f">={m} shared CN{c}" for m, c in groups],
                values,
                out_dir / "papers_fig5_synthetic.png",
                ylabel="images",
                title=f"DS and CDS sizes, synthetic street scene of "
                f"{results['synthetic_images']} images",
            )
        )
    evaluations = results["keyframes"]["evaluations"]
    series: dict[str, list] = {}
    # ILP keyframes only: greedy's counts are within a query of them (Tables 1-2 give both).
    for s in sel:
        if "evaluation" in s and s["method"] == "ilp":
            e = evaluations[s["evaluation"]]
            label = _GRAPH_SHORT[s["graph"]]
            series.setdefault(f"{label} registered", []).append((e["images"], e["registered"]))
            series.setdefault(f"{label} right place", []).append(
                (e["images"], e["correctly_localized"])
            )
    full = results["full"]
    written.append(
        plot_registered_vs_size(
            series,
            out_dir / "papers_tables12_registered.png",
            queries=results["queries_total"],
            full=(full["images"], full["registered"]),
            ylabel="queries",
            title="Held-out queries against keyframe-database size (ILP keyframes)",
        )
    )
    if results["points"]:
        series = {}
        for r in results["points"]:
            series.setdefault(f"{r['method']} {r['weights']}", []).append(
                (r["kept"], r["registered"])
            )
        written.append(
            plot_registered_vs_size(
                series,
                out_dir / "papers_park_points.png",
                queries=results["queries_total"],
                full=(results["points"][0]["model_points"], full["registered"]),
                xlabel="3D points kept",
                ylabel="registered queries",
                title="Park Tables 1-2: registered queries against points kept",
            )
        )
    return written


def update_benchmarks_md(path: Path, section_text: str) -> None:
    """Replace (or append) only this benchmark's ``##`` section of ``docs/benchmarks.md``."""
    text = path.read_text() if path.is_file() else "# Benchmarks\n"
    pattern = re.compile(rf"^{re.escape(SECTION)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(text):
        text = pattern.sub(lambda _: section_text.rstrip() + "\n\n", text)
    else:
        text = text.rstrip() + "\n\n" + section_text.rstrip() + "\n"
    write_text_atomic(path, text)


# --------------------------------------------------------------------------------------- main


def run(grid: Grid, *, seed: int, work: Path, config: IndexConfig) -> dict:
    started = time.perf_counter()
    split = split_places(grid.places, seed)
    for place, parts in split.items():
        log(f"{place}: {len(parts['database'])} database photos, queries {parts['queries']}")
    full_dir, fulls = build_full_database(split, work, config)
    database = LocalizationDatabase.open(full_dir)
    queries = QuerySet(split, work, fulls, Localizer(database))
    log("evaluating the full database")
    full = _row_counts(queries.evaluate(full_dir))
    log(
        f"full: {full['correctly_localized']} right, {full['registered']} registered of "
        f"{full['queries']}"
    )
    results = {
        "seed": seed,
        "split": split,
        "config": dataclasses.asdict(config),
        "database_images": len(database.image_names),
        "queries_total": len(queries.paths),
        "full": full,
    }
    results["keyframes"] = keyframe_experiments(database, grid, work, queries)
    results["points"] = point_experiments(database, grid, work, queries)
    results["synthetic"] = synthetic_keyframes(grid)
    results["synthetic_images"] = grid.synthetic_images
    results["storage"] = storage(full_dir)
    results["targets"] = targets(results)
    results["notes"] = NOTES
    results["machine"] = machine()
    results["elapsed_s"] = time.perf_counter() - started
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="reduced grid (CI, < 5 minutes)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the query split")
    parser.add_argument(
        "--work",
        type=Path,
        default=REPO / "bench" / "out" / "papers",
        help="cache of databases and linked photos",
    )
    parser.add_argument(
        "--results",
        type=Path,
        default=None,
        help="write the results JSON here (default WORK/results[-quick].json)",
    )
    parser.add_argument(
        "--docs",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="write docs/benchmarks.md and docs/figures (default: unless --quick)",
    )
    parser.add_argument("--vocab-size", type=int, default=None)
    parser.add_argument(
        "--from-results",
        type=Path,
        default=None,
        metavar="FILE.json",
        help="only render the tables, figures and docs of an earlier run",
    )
    args = parser.parse_args(argv)
    if args.from_results is not None:
        results = json.loads(args.from_results.read_text())
        return _publish(results, args, quick=results["command"].endswith("--quick"))
    if not SHARED.is_dir():
        print(
            f"{SHARED} is absent: the papers' experiments need the shared photo sets",
            file=sys.stderr,
        )
        return 2
    grid = QUICK if args.quick else FULL
    config = IndexConfig(vocab_size=args.vocab_size or (2000 if args.quick else 10000))
    results = run(grid, seed=args.seed, work=args.work, config=config)
    results["command"] = "bench/papers.py" + (" --quick" if args.quick else "")
    results_path = args.results or args.work / (
        "results-quick.json" if args.quick else "results.json"
    )
    write_text_atomic(results_path, json.dumps(results, indent=1, default=str))
    log(f"results in {results_path}")
    return _publish(results, args, quick=args.quick)


def _publish(results: dict, args: argparse.Namespace, *, quick: bool) -> int:
    """Print the Markdown section; write the figures (and docs unless told otherwise)."""
    results["targets"] = targets(results)
    results["notes"] = NOTES
    markdown = render_markdown(results)
    print(markdown)
    write_docs = (not quick) if args.docs is None else args.docs
    figure_dir = (REPO / "docs" / "figures") if write_docs else (args.work / "figures")
    for path in figures(results, figure_dir):
        log(f"wrote {path}")
    if write_docs:
        update_benchmarks_md(REPO / "docs" / "benchmarks.md", markdown)
        log("updated docs/benchmarks.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
