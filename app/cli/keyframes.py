"""``slimloc reduce-images``: keyframe selection on an image-similarity graph (issue 2).

Parse the arguments, load the graph, call :func:`app.core.keyframes.select_keyframes`, print
(or atomically write) its JSON. With a database directory and ``--write-db``, the reduced
database is written through :func:`app.core.reduce.reduce_database`, as the service does.
Everything a user can get wrong becomes an ``InputError``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from app.cli.database import COVISIBILITY_NEEDS_A_MODEL, require_model, write_reduced_database
from app.cli.output import emit_json
from app.core.errors import InputError
from app.core.graph import SimilarityGraph, read_graph
from app.core.keyframes import METHODS, select_keyframes
from app.core.reduce import GRAPHS


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "reduce-images",
        help="select keyframes: a minimum (connected) dominating set of a similarity graph",
        description="Select the fewest images such that every image has at least K selected "
        "neighbours (Havlena et al.), connected per graph component unless --no-connect. "
        "GRAPH is an edge list ('a b' or 'a b weight' per line, '#' comments) or a scipy "
        "sparse similarity matrix (.npz).",
    )
    parser.add_argument(
        "graph",
        type=Path,
        metavar="GRAPH",
        help="edge list, .npz, or a database directory made by `slimloc index` (DB_DIR)",
    )
    parser.add_argument(
        "--threshold",
        type=float,
        default=None,
        metavar="T",
        help="edge where similarity >= T (default: with a DB_DIR the 70%% quantile of its "
        "graph's within-place edges, see docs/keyframes.md; with a graph file every listed "
        "edge / stored non-zero)",
    )
    parser.add_argument(
        "--graph",
        dest="graph_kind",
        choices=GRAPHS,
        default="tfidf",
        help="with a DB_DIR: the image graph, tf-idf similarity (default, Havlena et al. "
        "Sec. 2.3) or covisibility (3D points shared in the database's SfM model; --threshold "
        "is then a number of points)",
    )
    parser.add_argument(
        "--cover-number",
        type=int,
        default=1,
        metavar="K",
        help="selected neighbours every image needs (default 1)",
    )
    parser.add_argument("--method", choices=METHODS, default="greedy", help="default greedy")
    parser.add_argument(
        "--no-connect",
        action="store_true",
        help="return the dominating set without connecting its components",
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="S",
        help="wall-clock limit of the whole selection, seconds",
    )
    parser.add_argument(
        "--mip-gap", type=float, default=1e-4, metavar="G", help="relative MIP gap (1e-4)"
    )
    parser.add_argument(
        "--output", type=Path, default=None, metavar="FILE.json", help="write JSON here"
    )
    parser.add_argument(
        "--write-db",
        type=Path,
        default=None,
        metavar="OUT_DIR",
        help="with a DB_DIR: write the keyframes' database (images, submodel) to OUT_DIR "
        "(replaced atomically if it is a database)",
    )
    parser.set_defaults(handler=reduce_images)


def load_graph_input(path: Path, threshold: float | None, graph: str = "tfidf") -> SimilarityGraph:
    """The similarity graph named on the command line: edge list, ``.npz`` or database."""
    if threshold is not None and not math.isfinite(threshold):
        raise InputError(f"must be a finite number, got {threshold}", field="--threshold")
    from app.core.database import LocalizationDatabase, is_database_dir  # OpenCV: only if needed

    if is_database_dir(path):
        if graph == "covisibility":
            require_model(path, needed_for=COVISIBILITY_NEEDS_A_MODEL, field="--graph")
        return LocalizationDatabase.open(path).keyframe_graph(graph=graph, threshold=threshold)[0]
    if graph != "tfidf":
        raise InputError(
            f"--graph {graph} needs a database directory (made by `slimloc index` with a "
            f"model); {path} is a graph file, whose edges are used as given",
            field="--graph",
        )
    return read_graph(path, threshold=threshold)


def reduce_images(args: argparse.Namespace) -> int:
    if args.cover_number < 1:
        raise InputError(f"must be >= 1, got {args.cover_number}", field="--cover-number")
    if args.time_limit is not None and not (args.time_limit > 0 and math.isfinite(args.time_limit)):
        raise InputError(f"must be > 0 seconds, got {args.time_limit}", field="--time-limit")
    if not (args.mip_gap >= 0 and math.isfinite(args.mip_gap)):
        raise InputError(f"must be >= 0, got {args.mip_gap}", field="--mip-gap")
    if args.write_db is not None:
        if args.threshold is not None and not math.isfinite(args.threshold):
            raise InputError(f"must be a finite number, got {args.threshold}", field="--threshold")
        params = {
            "graph": args.graph_kind,
            "cover_number": args.cover_number,
            "threshold": args.threshold,
            "connect": not args.no_connect,
            "time_limit": args.time_limit,
            "mip_gap": args.mip_gap,
        }
        summary = write_reduced_database(
            args.graph, args.write_db, kind="keyframes", method=args.method, params=params
        )
        emit_json(summary, args.output)
        return 0
    graph = load_graph_input(args.graph, args.threshold, args.graph_kind)
    selection = select_keyframes(
        graph,
        cover_number=args.cover_number,
        method=args.method,
        connect=not args.no_connect,
        time_limit=args.time_limit,
        mip_gap=args.mip_gap,
    )
    emit_json(selection.to_dict(), args.output)
    return 0
