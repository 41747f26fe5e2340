"""Hard localization benchmark: tourist-style queries, every shared place as a distractor.

    .venv/bin/python bench/localize.py [--datasets ../shared/datasets] [--work DIR]
        [--sets sacre_coeur,british_museum,lund_door,strecha_fountain_P11] [--variants all]
        [--methods paper,default,pycolmap] [--reductions]

The database holds every shared photo set as a place (six places, 84 photos): lund_door with its
COLMAP ground-truth model, strecha_fountain_P11, sacre_coeur and british_museum with pycolmap
models of all their photos (cached under ``--work``), sceaux_castle and strecha_castle_P30 as
photo-only distractors. Queries are leave-one-out: each photo of a query set is removed from the
database (``write_subset``: its features, its camera, and the points it leaves with fewer than
two observations) and localized as it is and as the tourist-style variants of
``bench/query_variants.py`` (crop/zoom to 30-60 % of the frame, 320-640 px, tilted 5-15 degrees,
JPEG 40, exposure, all at once; no EXIF). The vocabulary and idf stay those of the full database
(one held-out photo of 84 barely moves them; retraining per query would take hours here).

Methods, in the same run on the same queries:
- ``paper``: ``LocalizeConfig.paper()`` (Havlena et al.: homography, 4 px, >= 100 inliers, > 10 %);
- ``default``: ``LocalizeConfig()``;
- ``pycolmap``: ten lines of plain pycolmap: pycolmap SIFT (2,048 features, 1,024 px), FLANN
  with Lowe's ratio 0.8 against the mean descriptor of every point of the database, and
  ``estimate_and_refine_absolute_pose`` with focal estimation; its place is the place most of its
  inlier points belong to, registered with >= 12 inliers.

A pose is accurate when the camera centre lies within 5 % of the scene radius of the reference:
lund_door's ground-truth camera (the database model *is* that ground truth), strecha's calibrated
camera mapped into the model's frame by the similarity fitted on all its cameras, and for the
tourist sets the photo's camera in the model of all photos. The scene radius is the median
distance of the place's 3D points from their centroid. Variants keep the camera centre (they are
crops, scalings and rotations about the centre of projection's image), so one reference serves
all of a photo's variants.

With ``--reductions`` the same queries also run (default method) against reduced databases:
keyframes with default parameters on both graphs, and the points reduced to <= 12.5 % (the default
spread grid, and Park et al.'s problem with grid 1, side by side).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import shutil
import sys
import time
import zlib
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from app.core.database import IndexConfig, LocalizationDatabase, build_database  # noqa: E402
from app.core.evaluation import similarity_transform  # noqa: E402
from app.core.localize import LocalizeConfig, Localizer  # noqa: E402
from app.core.pose import qvec_to_rotation  # noqa: E402
from app.core.vocabulary import single_threaded  # noqa: E402
from bench.query_variants import VARIANT_KINDS, make_variant  # noqa: E402
from bench.retrieval import machine, versions  # noqa: E402

PLACES = (
    "lund_door",
    "sacre_coeur",
    "british_museum",
    "sceaux_castle",
    "strecha_castle_P30",
    "strecha_fountain_P11",
)
SFM_MODELS = ("strecha_fountain_P11", "sacre_coeur", "british_museum")
QUERY_SETS = ("sacre_coeur", "british_museum", "lund_door", "strecha_fountain_P11")
ACCURATE_FRACTION = 0.05


def log(message: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def full_database(datasets: Path, work: Path) -> LocalizationDatabase:
    """Every shared place in one database (built once under ``work``)."""
    from tests.sfm_cache import colmap_model

    output = work / "full"
    if not (output / "manifest.json").is_file():
        models: list[Path | None] = []
        for place in PLACES:
            if place == "lund_door":
                models.append(datasets / place / "colmap_ground_truth")
            elif place in SFM_MODELS:
                log(f"pycolmap model of {place} (cached)")
                models.append(colmap_model(datasets, work, place))
            else:
                models.append(None)
        log("indexing the full database")
        build_database(
            [datasets / place / "images" for place in PLACES],
            output,
            locations=list(PLACES),
            model_paths=models,
            config=IndexConfig(),
        )
    return LocalizationDatabase.open(output)


class References:
    """Reference camera centres (model frame) and scene radii per place."""

    def __init__(self, database: LocalizationDatabase, datasets: Path):
        model = database.model
        self.centre: dict[str, np.ndarray] = {}
        self.radius: dict[str, float] = {}
        place_of_image = {}
        for image_id, image in model.images.items():
            place = image.name.split("/", 1)[0]
            place_of_image[image_id] = place
            R = qvec_to_rotation(image.qvec)
            self.centre[image.name] = -R.T @ np.asarray(image.tvec)
        obs_place = np.array([place_of_image[int(i)] for i in np.asarray(model.obs_image_id)])
        xyz = np.asarray(model.xyz)
        obs_point = np.asarray(model.obs_point)
        for place in set(place_of_image.values()):
            rows = np.unique(obs_point[obs_place == place])
            points = xyz[rows]
            self.radius[place] = float(
                np.median(np.linalg.norm(points - points.mean(axis=0), axis=1))
            )
        self._strecha(datasets, "strecha_fountain_P11")

    def _strecha(self, datasets: Path, place: str) -> None:
        """Strecha's cameras (x ~ K R^T (X - C), centre C on row 8) in the model's frame."""
        folder = datasets / place / "gt_dense_cameras"
        truth = {
            f"{place}/{p.name.removesuffix('.camera')}": np.loadtxt(p, max_rows=8)[7]
            for p in sorted(folder.glob("*.camera"))
        }
        names = sorted(n for n in truth if n in self.centre)
        if len(names) < 3:
            return
        s, R, t = similarity_transform(
            np.array([truth[n] for n in names]), np.array([self.centre[n] for n in names])
        )
        for name, centre in truth.items():
            self.centre[name] = s * R @ centre + t

    def accurate(self, name: str, place: str, pose: dict | None) -> bool | None:
        """True/False for a query with a reference, None without one."""
        if name not in self.centre or place not in self.radius:
            return None
        if pose is None:
            return False
        error = np.linalg.norm(np.asarray(pose["center"]) - self.centre[name])
        return bool(error <= ACCURATE_FRACTION * self.radius[place])


class PlainPycolmap:
    """The issue's ten-line pycolmap baseline: global 2D-3D matching, pose with focal estimation."""

    def __init__(self, database: LocalizationDatabase):
        import cv2
        import pycolmap

        from app.core.features import descriptors_unit

        usable = database.points.num_observations >= 2
        self.rows = np.flatnonzero(usable)
        self.xyz = np.asarray(database.model.xyz)[self.rows]
        self.unit = np.ascontiguousarray(descriptors_unit(database.points.mean[self.rows]))
        model = database.model
        place_of_image = {iid: im.name.split("/", 1)[0] for iid, im in model.images.items()}
        first_obs = {}
        for image_id, point in zip(
            np.asarray(model.obs_image_id), np.asarray(model.obs_point), strict=True
        ):
            first_obs.setdefault(int(point), place_of_image[int(image_id)])
        self.place = np.array([first_obs.get(int(r), "") for r in self.rows])
        self.matcher = cv2.FlannBasedMatcher({"algorithm": 1, "trees": 4}, {"checks": 64})
        self.matcher.add([self.unit.astype(np.float32)])
        self.matcher.train()
        options = pycolmap.FeatureExtractionOptions()
        options.max_image_size = 1024
        options.sift.max_num_features = 2048
        self.sift = pycolmap.Sift(options, device=pycolmap.Device.cpu)

    def localize(self, data: bytes) -> dict:
        import cv2
        import pycolmap

        gray = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE)
        height, width = gray.shape
        scale = min(1.0, 1024 / max(width, height))
        small = cv2.resize(gray, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        keypoints, descriptors = self.sift.extract(
            np.ascontiguousarray(small.astype(np.float32) / 255)
        )
        descriptors = descriptors / np.linalg.norm(descriptors, axis=1, keepdims=True)
        knn = self.matcher.knnMatch(descriptors.astype(np.float32), k=2)
        pairs = [
            (m.queryIdx, m.trainIdx)
            for m, n in (p for p in knn if len(p) == 2)
            if m.distance < 0.8 * n.distance
        ]
        if len(pairs) < 12:
            return {"location": None, "pose": None}
        q, p = np.array(pairs).T
        xy = keypoints[q, :2].astype(np.float64) / scale
        camera = pycolmap.Camera(
            model="SIMPLE_PINHOLE",
            width=width,
            height=height,
            params=[1.2 * max(width, height), width / 2, height / 2],
        )
        estimation = pycolmap.AbsolutePoseEstimationOptions()
        estimation.estimate_focal_length = True
        result = pycolmap.estimate_and_refine_absolute_pose(xy, self.xyz[p], camera, estimation)
        if result is None or int(result["num_inliers"]) < 12:
            return {"location": None, "pose": None}
        rigid = result["cam_from_world"]
        R = np.asarray(rigid.rotation.matrix())
        centre = -R.T @ np.asarray(rigid.translation)
        inlier_places = self.place[p[np.asarray(result["inlier_mask"], bool)]]
        values, counts = np.unique(inlier_places, return_counts=True)
        return {
            "location": str(values[np.argmax(counts)]),
            "pose": {"center": centre.tolist(), "inliers": int(result["num_inliers"])},
        }


def without_place(full: LocalizationDatabase, place: str, work: Path) -> Path:
    """The full database without any image of ``place`` (cached)."""
    target = work / "absent" / place
    if not (target / "manifest.json").is_file():
        if target.exists():
            shutil.rmtree(target)
        target.parent.mkdir(parents=True, exist_ok=True)
        keep = [n for n, p in zip(full.image_names, full.locations, strict=True) if p != place]
        full.write_subset(target, keep_images=keep)
    return target


def leave_one_out(full: LocalizationDatabase, name: str, work: Path) -> Path:
    """The full database without the image ``name`` (cached)."""
    target = work / "loo" / name.replace("/", "__")
    if not (target / "manifest.json").is_file():
        if target.exists():
            shutil.rmtree(target)
        target.parent.mkdir(parents=True, exist_ok=True)
        full.write_subset(target, keep_images=[n for n in full.image_names if n != name])
    return target


REDUCTIONS = {
    # name: (kind, method, params); the "<= 12.5%" ones get the largest min_points (b) whose
    # cover of the full database, by the same method, weights and grid, keeps at most 12.5 % of
    # it. "grid 1" is Park et al.'s problem (no spread cells); the others take the default grid.
    "keyframes tfidf greedy": ("keyframes", "greedy", {}),
    "keyframes tfidf ilp": ("keyframes", "ilp", {}),
    "keyframes covisibility greedy": ("keyframes", "greedy", {"graph": "covisibility"}),
    "both tfidf greedy": ("both", "greedy", {}),
    "both covisibility greedy": ("both", "greedy", {"graph": "covisibility"}),
    "points <= 12.5%": ("points", "greedy", {"weights": "uniform"}),
    "points grid 1 <= 12.5%": ("points", "greedy", {"weights": "uniform", "grid": 1}),
    "points visibility <= 12.5%": ("points", "greedy", {"weights": "visibility"}),
    "points ilp <= 12.5%": ("points", "ilp", {"weights": "uniform", "time_limit": 60}),
}


def min_points_for_fraction(
    full: LocalizationDatabase, fraction: float, method: str, params: dict
) -> int:
    """The largest b whose cover (``method``, the ``weights`` and grid of ``params``) keeps at
    most ``fraction`` of the full model's points (bisection; a cover grows with b)."""
    from app.core.pointcover import cell_visibility_matrix, min_point_cover, visibility_matrix
    from app.core.reduce import point_grid

    visibility, _ = visibility_matrix(full.model)
    grid = point_grid(params)
    cells = cell_visibility_matrix(full.model, grid) if grid > 1 else None
    total = visibility.shape[1]
    low, high = 1, 2000
    while low < high:
        middle = (low + high + 1) // 2
        cover = min_point_cover(
            visibility,
            min_points=middle,
            method=method,
            weights=params["weights"],
            cells=cells,
            time_limit=60,
        )
        if len(cover.selected) <= fraction * total:
            low = middle
        else:
            high = middle - 1
    return low


def reduced(loo: Path, name: str, setting: str, params: dict, work: Path) -> Path:
    """The reduction ``setting`` of the leave-one-out database ``loo`` (cached)."""
    from app.core.reduce import reduce_database

    kind, method, _ = REDUCTIONS.get(setting) or ("keyframes", "ilp", None)
    # Cached by the parameters too: a changed b, grid or method is another reduction.
    key = zlib.crc32(json.dumps([kind, method, params], sort_keys=True).encode())
    folder = f"{setting.replace(' ', '_').replace('%', '')}-{key:08x}"
    target = work / "reduced" / folder / loo.name
    if not (target / "manifest.json").is_file():
        if target.exists():
            shutil.rmtree(target)
        target.parent.mkdir(parents=True, exist_ok=True)
        params = dict(params)
        if "threshold_quantile" in params:
            # --keyframe-quantiles: the threshold the default rule would pick at that quantile.
            from app.core.graph import default_threshold

            graph = LocalizationDatabase.open(loo).similarity_graph()
            params["threshold"] = default_threshold(graph, params.pop("threshold_quantile"))
        reduce_database(loo, target, kind=kind, method=method, params=params)
    return target


def config_of(method: str) -> LocalizeConfig:
    """``paper`` or ``default``, optionally with changed fields (``default+top_k=50``)."""
    preset, *changes = method.split("+")
    values = {}
    for change in changes:
        field, _, value = change.partition("=")
        default = getattr(LocalizeConfig(), field, None)
        if default is None:
            raise SystemExit(f"unknown LocalizeConfig field {field!r} in {method!r}")
        if isinstance(default, bool):
            values[field] = value.lower() in ("1", "true", "yes")
        else:
            values[field] = type(default)(value)
    if preset not in ("paper", "default"):
        raise SystemExit(f"unknown method {method!r}")
    return LocalizeConfig.preset(preset, **values)


def pct(values, q) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q)) if len(values) else float("nan")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--datasets", type=Path, default=ROOT.parent / "shared" / "datasets")
    parser.add_argument("--work", type=Path, default=ROOT / ".cache" / "bench" / "localize")
    parser.add_argument("--sets", default=",".join(QUERY_SETS))
    parser.add_argument("--variants", default="original," + ",".join(VARIANT_KINDS))
    parser.add_argument(
        "--methods",
        default="paper,default,pycolmap",
        help="paper, default, pycolmap, or a preset with changed LocalizeConfig fields, e.g. "
        "default+top_k=50+place_margin=1.2",
    )
    parser.add_argument("--limit", type=int, default=0, help="at most this many photos per set")
    parser.add_argument("--verbose", action="store_true", help="one line per query")
    parser.add_argument(
        "--absent",
        action="store_true",
        help="also localize every query against the database without its place (every "
        "answer but none is wrong): the false-positive rate on photos of unknown places",
    )
    parser.add_argument(
        "--reductions",
        action="store_true",
        help="also localize (default method) against reduced databases: "
        + ", ".join(REDUCTIONS).replace("%", "%%"),
    )
    parser.add_argument(
        "--only",
        default="",
        help="with --reductions: only the reductions whose name contains this, or one of these "
        "comma-separated strings (e.g. points, or 'points <=,grid 1')",
    )
    parser.add_argument(
        "--keyframe-quantiles",
        default="",
        help="also localize against tf-idf ILP keyframe reductions thresholded at these edge "
        "quantiles (comma-separated, e.g. 0.5,0.7,0.9): the trade-off behind the default",
    )
    args = parser.parse_args(argv)
    datasets = args.datasets.resolve()
    work = args.work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    sets = [s for s in args.sets.split(",") if s]
    kinds = [k for k in args.variants.split(",") if k]
    methods = [m for m in args.methods.split(",") if m]

    with single_threaded():
        full = full_database(datasets, work)
        references = References(full, datasets)
        settings = {"full": None}
        if args.absent:
            settings["absent place"] = None
        if args.reductions:
            for setting, (_, method, params) in REDUCTIONS.items():
                if not any(part in setting for part in args.only.split(",")):
                    continue
                settings[setting] = dict(params)
                if setting.endswith("<= 12.5%"):
                    b = min_points_for_fraction(full, 0.125, method, params)
                    log(f"{setting}: min_points b = {b}")
                    settings[setting]["min_points"] = b
        for quantile in (float(q) for q in args.keyframe_quantiles.split(",") if q):
            settings[f"keyframes tfidf ilp, quantile {quantile:g}"] = {
                "threshold_quantile": quantile
            }
        # (setting, method, set, kind) -> outcomes, times, accurate pose flags; sizes per setting
        outcome: dict[tuple, list[str]] = defaultdict(list)
        times: dict[tuple, list[float]] = defaultdict(list)
        accurate: dict[tuple, list[bool]] = defaultdict(list)
        sizes: dict[str, list[tuple[int, int]]] = defaultdict(list)
        margins: dict[str, list[tuple[str, int, int]]] = defaultdict(list)
        started = time.perf_counter()
        for place in sets:
            names = [n for n in full.image_names if n.startswith(place + "/")]
            if args.limit:
                names = names[: args.limit]
            absent_path = without_place(full, place, work) if args.absent else None
            for name in names:
                path = datasets / place / "images" / name.split("/", 1)[1]
                loo_path = leave_one_out(full, name, work)
                localizers = {}
                for setting, params in settings.items():
                    db_path = {"full": loo_path, "absent place": absent_path}.get(setting)
                    if db_path is None:
                        db_path = reduced(loo_path, name, setting, params, work)
                    database = LocalizationDatabase.open(db_path)
                    stats = database.stats()
                    sizes[setting].append((stats["images"], stats["points"]))
                    for method in methods if setting in ("full", "absent place") else ["default"]:
                        if method == "pycolmap":
                            localizers[setting, method] = PlainPycolmap(database)
                        else:
                            localizers[setting, method] = Localizer(database, config_of(method))
                for kind in kinds:
                    data = (
                        path.read_bytes()
                        if kind == "original"
                        else make_variant(path, kind, seed=zlib.crc32(f"{name}:{kind}".encode()))
                    )
                    for (setting, method), localizer in localizers.items():
                        clock = time.perf_counter()
                        if method == "pycolmap":
                            result = localizer.localize(data)
                        else:
                            result = localizer.localize(data, name=f"{name}:{kind}")
                        elapsed = time.perf_counter() - clock
                        location = result["location"]
                        verdict = (
                            "none"
                            if location is None
                            else ("right" if location == place else "wrong")
                        )
                        if setting == "absent place":
                            # The place is not in this database: any answer is wrong.
                            verdict = "none" if location is None else "wrong"
                        key = (setting, method, place, kind)
                        outcome[key].append(verdict)
                        times[key].append(elapsed)
                        flag = references.accurate(name, place, result["pose"])
                        if flag is not None:
                            accurate[key].append(flag)
                        if method == "default" and result.get("match"):
                            runner_up = result["match"]["runner_up"]
                            margins[setting].append(
                                (
                                    verdict,
                                    result["match"]["inliers"],
                                    runner_up["inliers"] if runner_up else 0,
                                )
                            )
                        if args.verbose:
                            pose = result["pose"]
                            log(
                                f"{setting[:12]:12s} {method:8s} {name}:{kind:9s} {verdict:5s} "
                                f"pose={'-' if pose is None else pose['inliers']} "
                                f"acc={flag} {elapsed * 1000:.0f} ms "
                                f"{result.get('reason') or ''}"
                            )
            log(f"{place} done after {time.perf_counter() - started:.0f} s")

    print_table(outcome, times, accurate, methods, sets, kinds)
    print_margins(margins["full"])
    if args.absent:
        print_absent(outcome, methods, sets, kinds)
    if len(settings) > 1 + args.absent:
        print_reductions(outcome, accurate, sizes, sets, kinds, settings)
    return 0


def print_absent(outcome, methods, sets, kinds) -> None:
    """Photos of a place the database does not hold: wrong answers (any place) per method."""
    print(
        "\n| place absent from the database | "
        + " | ".join(f"{m}: wrong/none" for m in methods)
        + " |"
    )
    print("|---|" + "---|" * len(methods))
    for place in [*sets, "all"]:
        cells = []
        for method in methods:
            verdicts = [
                v
                for p in (sets if place == "all" else [place])
                for k in kinds
                for v in outcome.get(("absent place", method, p, k), [])
            ]
            wrong = verdicts.count("wrong")
            share = 100 * wrong / max(1, len(verdicts))
            cells.append(f"{wrong}/{verdicts.count('none')} ({share:.1f} % wrong)")
        print(f"| {place} | " + " | ".join(cells) + " |")


def print_margins(margins: list[tuple[str, int, int]]) -> None:
    """How far the default's answers were from its acceptance bar: the winner's inliers against
    the best other place's (runner_up), for the right and the wrong answers."""
    if not margins:
        return
    print(
        "\n| default's answers | count | winner inliers (min / median) | runner-up inliers "
        "(median / max) | winner / runner-up (min / median) |"
    )
    print("|---|---|---|---|---|")
    for verdict in ("right", "wrong"):
        rows = [(w, r) for v, w, r in margins if v == verdict]
        if not rows:
            print(f"| {verdict} | 0 | | | |")
            continue
        winners = np.array([w for w, _ in rows], float)
        rivals = np.array([r for _, r in rows], float)
        ratio = winners / np.maximum(rivals, 1)
        print(
            f"| {verdict} | {len(rows)} | {winners.min():.0f} / {np.median(winners):.0f} "
            f"| {np.median(rivals):.0f} / {rivals.max():.0f} "
            f"| {ratio.min():.1f} / {np.median(ratio):.1f} |"
        )


def print_reductions(outcome, accurate, sizes, sets, kinds, settings) -> None:
    """One row per reduction: sizes, recognitions and accurate poses against the full database."""
    print(
        "\n| database (default method) | images | points | right/wrong/none | right vs full "
        "| accurate poses | accurate vs full |"
    )
    print("|---|---|---|---|---|---|---|")

    def totals(setting):
        verdicts = [
            v for p in sets for k in kinds for v in outcome.get((setting, "default", p, k), [])
        ]
        flags = [
            f for p in sets for k in kinds for f in accurate.get((setting, "default", p, k), [])
        ]
        return verdicts, flags

    full_verdicts, full_flags = totals("full")
    full_right, full_good = full_verdicts.count("right"), sum(full_flags)
    for setting in settings:
        if setting == "absent place":
            continue
        verdicts, flags = totals(setting)
        images = np.mean([i for i, _ in sizes[setting]])
        points = np.mean([p for _, p in sizes[setting]])
        full_images = np.mean([i for i, _ in sizes["full"]])
        full_points = np.mean([p for _, p in sizes["full"]])
        right = verdicts.count("right")
        print(
            f"| {setting} | {images:.0f} ({100 * images / full_images:.0f} %) "
            f"| {points:.0f} ({100 * points / max(full_points, 1):.1f} %) "
            f"| {right}/{verdicts.count('wrong')}/{verdicts.count('none')} "
            f"| {100 * right / max(full_right, 1):.1f} % | {sum(flags)}/{len(flags)} "
            f"| {100 * sum(flags) / max(full_good, 1):.1f} % |"
        )


def print_table(outcome, times, accurate, methods, sets, kinds) -> None:
    print(f"\n{dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC, {machine()}; {versions()}\n")
    print(
        "| set | variant | "
        + " | ".join(f"{m}: right/wrong/none, median s, accurate poses" for m in methods)
        + " |"
    )
    print("|---|---|" + "---|" * len(methods))
    totals = defaultdict(lambda: [0, 0, 0, [], 0, 0])
    for place in sets:
        for kind in kinds + ["all"]:
            cells = []
            for method in methods:
                if kind == "all":
                    keys = [(method, place, k) for k in kinds]
                else:
                    keys = [(method, place, kind)]
                verdicts = [v for k in keys for v in outcome.get(("full", *k), [])]
                elapsed = [t for k in keys for t in times.get(("full", *k), [])]
                flags = [f for k in keys for f in accurate.get(("full", *k), [])]
                right, wrong = verdicts.count("right"), verdicts.count("wrong")
                none = verdicts.count("none")
                if kind != "all":
                    total = totals[method]
                    total[0] += right
                    total[1] += wrong
                    total[2] += none
                    total[3] += elapsed
                    total[4] += sum(flags)
                    total[5] += len(flags)
                poses = f"{sum(flags)}/{len(flags)}" if flags else "-"
                cells.append(f"{right}/{wrong}/{none}, {pct(elapsed, 50):.2f}, {poses}")
            label = f"**{kind}**" if kind == "all" else kind
            print(f"| {place} | {label} | " + " | ".join(cells) + " |")
    cells = []
    for method in methods:
        right, wrong, none, elapsed, good, posed = totals[method]
        n = max(1, right + wrong + none)
        cells.append(
            f"{right}/{wrong}/{none} ({100 * right / n:.1f} % right, {100 * wrong / n:.1f} % "
            f"wrong), {pct(elapsed, 50):.2f}, {good}/{posed}"
        )
    print("| **all** | | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    raise SystemExit(main())
