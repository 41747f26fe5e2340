"""``slimloc evaluate``: how well a (reduced) database localizes a set of photos of known places.

Prints the measures of Havlena et al. Tables 1, 2 and 4 -- correctly, wrongly and not localized
queries, registered queries -- and, with ``--ground-truth``, the median and quartile position and
rotation errors after a similarity alignment (Sec. 3.4), as JSON; ``--report DIR`` also writes a
Markdown report with plots.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from app.cli.output import emit_json
from app.core.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "evaluate",
        help="measure place recognition and pose accuracy of a database on query photos",
        description="Localize every photo of each QUERIES_DIR (one place per folder: its name, "
        "or --location) against DB_DIR and print correctly / wrongly / not localized counts, "
        "registered poses and, with --ground-truth, pose errors after a similarity alignment.",
    )
    parser.add_argument("database", metavar="DB_DIR", type=Path, help="a slimloc database")
    parser.add_argument(
        "queries",
        metavar="QUERIES_DIR",
        type=Path,
        nargs="+",
        help="folders of query photos, one place each",
    )
    parser.add_argument(
        "--location",
        action="append",
        default=None,
        metavar="LABEL",
        help="expected place of each QUERIES_DIR, in order (default: the folder name)",
    )
    parser.add_argument(
        "--ground-truth",
        type=Path,
        default=None,
        metavar="MODEL_DIR",
        help="SfM model (COLMAP, Bundler or NVM) with poses of the database images and the "
        "queries, matched by image name",
    )
    parser.add_argument(
        "--compare",
        action="append",
        type=Path,
        default=[],
        metavar="DB_DIR",
        help="also evaluate this database (e.g. another reduction) on the same queries",
    )
    parser.add_argument(
        "--report",
        type=Path,
        default=None,
        metavar="DIR",
        help="write DIR/report.md with PNG plots",
    )
    parser.add_argument(
        "--output",
        type=Path,
        default=None,
        metavar="FILE.json",
        help="write the JSON here instead of stdout",
    )
    parser.add_argument(
        "--min-inliers",
        type=int,
        default=12,
        help="pose inliers for a query to count as registered (default 12)",
    )
    parser.set_defaults(handler=run_evaluate)


def _query_set(directories: list[Path], locations: list[str] | None) -> tuple[list, list]:
    from app.core.features import list_images

    if locations is not None and len(locations) != len(directories):
        raise InputError(
            f"{len(locations)} --location labels for {len(directories)} query folders; give one "
            "per folder or none",
            field="--location",
        )
    queries, expected = [], []
    for index, directory in enumerate(directories):
        images = list_images(directory)
        label = locations[index] if locations is not None else directory.resolve().name
        queries += images
        expected += [label] * len(images)
    return queries, expected


def evaluate_database(db_dir: Path, queries, expected, *, ground_truth, min_inliers: int) -> dict:
    """Open ``db_dir``, localize the queries and return its stats plus the evaluation dict."""
    from app.core.database import LocalizationDatabase
    from app.core.evaluation import evaluate_queries
    from app.core.localize import Localizer

    database = LocalizationDatabase.open(db_dir)
    result = evaluate_queries(
        Localizer(database),
        queries,
        expected_locations=expected,
        ground_truth=ground_truth,
        min_registered_inliers=min_inliers,
    )
    return {"database": str(db_dir), "stats": database.stats(), **result}


def _parent_database(db_dir: Path) -> Path | None:
    """The database ``db_dir`` was reduced from (its manifest's provenance), if still there."""
    from app.core.database import is_database_dir

    try:
        manifest = json.loads((db_dir / "manifest.json").read_text())
    except (OSError, ValueError):
        return None
    parent = (manifest.get("provenance") or {}).get("parent")
    return Path(parent) if parent and is_database_dir(Path(parent)) else None


def run_evaluate(args: argparse.Namespace) -> int:
    from app.core.report import EvaluatedDatabase, write_evaluation_report

    if args.min_inliers < 1:
        raise InputError("must be a positive number of inliers", field="--min-inliers")
    queries, expected = _query_set(list(args.queries), args.location)
    ground_truth = None
    if args.ground_truth is not None:
        from app.core.sfm_io import read_model

        ground_truth = read_model(args.ground_truth)
    evaluations = [
        evaluate_database(
            db_dir, queries, expected, ground_truth=ground_truth, min_inliers=args.min_inliers
        )
        for db_dir in [args.database, *args.compare]
    ]
    output = dict(evaluations[0])
    if args.compare:
        output["compared"] = evaluations[1:]
    if args.report is not None:
        runs = [
            EvaluatedDatabase(
                label=Path(e["database"]).name,
                result=e,
                stats=e["stats"],
                db_dir=Path(e["database"]),
                parent_dir=_parent_database(Path(e["database"])),
            )
            for e in evaluations
        ]
        report = write_evaluation_report(
            args.report,
            runs,
            notes=[f"{len(queries)} query photos from {len(args.queries)} folder(s)."],
        )
        output["report"] = str(report)
    emit_json(output, args.output)
    for e in evaluations:
        print(
            f"{e['database']}: {e['correctly_localized']} correct, {e['wrongly_localized']} "
            f"wrong, {e['not_localized']} not localized, {e['registered']} registered "
            f"of {e['queries']} queries",
            file=sys.stderr,
        )
    return 0
