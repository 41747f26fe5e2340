"""``slimloc index`` (photos -> database) and ``slimloc localize`` (photo -> place, pose).

``index`` writes a database directory (docs/localization.md): features, vocabulary, tf-idf,
the similarity graph ``graph.npz`` that ``slimloc reduce-images`` reads, and with ``--model`` the
3D points with descriptor statistics. ``localize`` prints, as a JSON list, per query: ``image``,
``location``, ``match`` (``image``, ``score``, ``inliers``, ``inlier_ratio``) or null, ``pose``
(``qvec``, ``tvec`` cam_from_world, ``center``, ``inliers``) or null and ``timing_ms``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from app.cli.output import emit_json
from app.core.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
    index = subparsers.add_parser(
        "index",
        help="build a localization database from folders of photos (and an SfM model)",
        description="Index IMAGES_DIR folders (each one place: its folder name, or --location) "
        "into DB_DIR: SIFT features, a visual vocabulary, tf-idf vectors, the image similarity "
        "graph (DB_DIR/graph.npz, for `slimloc reduce-images`) and, with --model, the 3D points "
        "with descriptor statistics for 6-DoF pose.",
    )
    index.add_argument(
        "images",
        metavar="IMAGES_DIR",
        type=Path,
        nargs="+",
        help="folders of photos, one place each",
    )
    index.add_argument(
        "--output",
        "-o",
        metavar="DB_DIR",
        type=Path,
        required=True,
        help="database directory to write (replaced atomically if it is one)",
    )
    index.add_argument(
        "--model",
        metavar="MODEL_DIR",
        type=Path,
        action="append",
        default=None,
        help="SfM model of the photos (COLMAP folder, bundle.out, .nvm); a "
        "database.db beside a COLMAP model supplies its exact features. Give it "
        "once for all folders, or once per folder",
    )
    index.add_argument(
        "--vocab-size",
        metavar="N",
        type=int,
        default=10000,
        help="visual words (default 10000; 10k-200k practical)",
    )
    index.add_argument(
        "--max-features",
        metavar="N",
        type=int,
        default=4096,
        help="SIFT features per image, the strongest (default 4096)",
    )
    index.add_argument(
        "--max-size",
        metavar="PX",
        type=int,
        default=1024,
        help="resize photos to this long side (default 1024)",
    )
    index.add_argument(
        "--max-pixels",
        metavar="N",
        type=int,
        default=50_000_000,
        help="refuse photos with more pixels (default 50000000)",
    )
    index.add_argument(
        "--location",
        metavar="LABEL",
        action="append",
        default=None,
        help="place name of each IMAGES_DIR, in order (default: folder names)",
    )
    index.add_argument(
        "--vocabulary",
        metavar="PATH",
        type=Path,
        default=None,
        help="reuse the vocabulary of a database directory (or vocabulary.npz)",
    )
    index.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    index.set_defaults(handler=run_index)

    localize = subparsers.add_parser(
        "localize",
        help="recognize the place of photos (and their 6-DoF pose) against a database",
        description="Localize each IMAGE against DB_DIR and print a JSON list with, per photo: "
        "image, location, match, pose (cam_from_world qvec/tvec, center, inliers), reason (why "
        "there is no place or no pose, else null) and timing_ms.",
    )
    localize.add_argument("database", metavar="DB_DIR", type=Path, help="a slimloc database")
    localize.add_argument(
        "queries",
        metavar="IMAGE",
        type=Path,
        nargs="+",
        help="photos to localize (or a folder of photos)",
    )
    localize.add_argument(
        "--output",
        "-o",
        metavar="FILE.json",
        type=Path,
        default=None,
        help="write the JSON here instead of stdout",
    )
    localize.add_argument(
        "--verification",
        choices=("default", "paper"),
        default="default",
        help="default: fundamental matrix (MAGSAC++), a place accepted with >= 15 inliers and "
        "1.5x the best other place's; paper: Havlena et al.'s homography, 4 px, >= 100 inliers, "
        "ratio > 10%% (see docs/localization.md)",
    )
    localize.add_argument(
        "--top-k", type=int, default=None, help="candidates verified (default 20; paper 5)"
    )
    localize.add_argument(
        "--min-inliers",
        type=int,
        default=None,
        help="two-view inliers a place needs at least (default 15; paper 100)",
    )
    localize.add_argument(
        "--pose-matching",
        choices=("mahalanobis", "ratio"),
        default="mahalanobis",
        help="2D-3D match test around the matched image: Park et al. Eq. (6) or Lowe's ratio",
    )
    localize.set_defaults(handler=run_localize)


def _positive(value: int, option: str) -> int:
    if value <= 0:
        raise InputError(f"must be a positive integer, got {value}", field=option)
    return value


def run_index(args: argparse.Namespace) -> int:
    from app.core.database import IndexConfig, build_database

    config = IndexConfig(
        vocab_size=_positive(args.vocab_size, "--vocab-size"),
        max_features=_positive(args.max_features, "--max-features"),
        max_size=_positive(args.max_size, "--max-size"),
        max_pixels=_positive(args.max_pixels, "--max-pixels"),
        seed=args.seed,
    )
    models = args.model or []
    model_path = models[0] if len(models) == 1 else None
    model_paths = models if len(models) > 1 else None
    if model_paths is not None and len(model_paths) != len(args.images):
        raise InputError(
            f"{len(model_paths)} models for {len(args.images)} folders: give one --model for "
            "all folders or one per folder",
            field="--model",
        )
    output = build_database(
        args.images,
        args.output,
        model_path=model_path,
        model_paths=model_paths,
        locations=args.location,
        config=config,
        vocabulary_path=args.vocabulary,
    )
    from app.core.database import LocalizationDatabase

    database = LocalizationDatabase.open(output)
    summary = {"database": str(output), **database.stats(), "graph": database.manifest["graph"]}
    print(json.dumps(summary, indent=2))
    return 0


def _expand_queries(paths: list[Path]) -> list[Path]:
    from app.core.features import list_images

    out: list[Path] = []
    for path in paths:
        if path.is_dir():
            out += list_images(path)
        elif path.is_file():
            out.append(path)
        else:
            raise InputError(f"no such image file or folder: {path}", field=str(path))
    return out


def run_localize(args: argparse.Namespace) -> int:
    from app.core.database import LocalizationDatabase, is_database_dir
    from app.core.localize import LocalizeConfig, Localizer

    database = LocalizationDatabase.open(args.database)
    changes: dict[str, object] = {"pose_matching": args.pose_matching}
    if args.top_k is not None:
        changes["top_k"] = _positive(args.top_k, "--top-k")
    if args.min_inliers is not None:
        changes["min_inliers"] = _positive(args.min_inliers, "--min-inliers")
    config = LocalizeConfig.preset(args.verification, **changes)
    localizer = Localizer(database, config)
    results = []
    for query in args.queries:
        if is_database_dir(query):
            # A database of query photos: its stored features are localized (same vocabulary).
            results += localizer.localize_database(LocalizationDatabase.open(query))
            continue
        for path in _expand_queries([query]):
            results.append(localizer.localize(path, name=str(path)))
    emit_json(results, args.output)
    return 0
