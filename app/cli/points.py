"""``slimloc reduce-points``: the smallest point set every image still sees b times (Park et al.).

Reads an SfM model (a COLMAP folder, a Bundler ``.out`` or an ``.nvm``), optionally restricts it
to keyframes first (``--keep-images``, Havlena et al. Sec. 3.4), selects points by the greedy
K-cover of Li et al. or the ILPs of Park et al. Eq. (2)-(5), and prints the selection as JSON;
``--write-model DIR`` also writes the reduced model as a COLMAP binary model.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from app.cli.database import POINTS_NEED_A_MODEL, require_model, write_reduced_database
from app.cli.output import emit_json
from app.core.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "reduce-points",
        help="reduce an SfM model's points so every image keeps at least B of them",
        description="Select the fewest points of MODEL such that every image still sees at "
        "least min(B, points it sees) of them: the greedy K-cover of Li et al. (ECCV 2010) or "
        "the exact ILPs of Park et al. (Eq. (2) uniform, (3) --weights visibility, (4) "
        "--cooccurrence W, (5) --slack LAMBDA). Prints JSON with the selected point ids.",
    )
    parser.add_argument(
        "model",
        metavar="MODEL",
        type=Path,
        help="a COLMAP model folder (binary or text), a Bundler bundle.out, an .nvm file, or a "
        "database directory made by `slimloc index --model` (DB_DIR)",
    )
    parser.add_argument(
        "--min-points", type=int, default=20, metavar="B", help="points each image keeps (20)"
    )
    parser.add_argument(
        "--grid",
        type=int,
        default=None,
        metavar="G",
        help="spread: each of an image's G x G cells also keeps ceil(B / G^2) of its points "
        "(default 3, or 1 with --cooccurrence; 1 is Park et al.'s problem)",
    )
    parser.add_argument("--method", choices=("greedy", "ilp"), default="greedy")
    parser.add_argument(
        "--weights",
        choices=("uniform", "visibility"),
        default="uniform",
        help="point costs: 1 (Eq. (2)) or q_max - q_i from visibility counts (Eq. (3))",
    )
    parser.add_argument(
        "--slack",
        type=float,
        default=None,
        metavar="LAMBDA",
        help="soft constraints: each missing point of an image costs LAMBDA (Eq. (5))",
    )
    parser.add_argument(
        "--cooccurrence",
        type=float,
        default=0.0,
        metavar="W",
        help="penalty W per image seeing both of two kept points (Eq. (4)); 0 = off",
    )
    parser.add_argument(
        "--keep-images",
        type=Path,
        default=None,
        metavar="LIST",
        help="reduce the submodel of these images first: a text file with one image name per "
        'line, or the JSON of `slimloc reduce-images` (its "selected" names)',
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=300.0,
        metavar="S",
        help="ILP time limit in seconds (300); the best solution and its bound are returned",
    )
    parser.add_argument(
        "--mip-gap", type=float, default=1e-4, metavar="G", help="ILP relative gap (1e-4)"
    )
    parser.add_argument(
        "--max-cooccurrence-terms",
        type=int,
        default=None,
        metavar="N",
        help="refuse Eq. (4) models needing more auxiliary variables (default 2,000,000)",
    )
    parser.add_argument(
        "--output", type=Path, default=None, metavar="FILE.json", help="write JSON here"
    )
    parser.add_argument(
        "--write-model",
        type=Path,
        default=None,
        metavar="DIR",
        help="write the reduced model here (COLMAP binary)",
    )
    parser.add_argument(
        "--write-db",
        type=Path,
        default=None,
        metavar="OUT_DIR",
        help="with a DB_DIR: write the database with only the kept points to OUT_DIR "
        "(replaced atomically if it is a database)",
    )
    parser.set_defaults(handler=reduce_points_command)


def load_model_input(path: Path):  # noqa: ANN201 - SfmModel, imported lazily
    """The SfM model a ``reduce-points`` MODEL names: COLMAP folder, .out, .nvm or DB_DIR."""
    from app.core.database import LocalizationDatabase, is_database_dir
    from app.core.sfm_io import read_model

    if is_database_dir(path):
        require_model(path, needed_for=POINTS_NEED_A_MODEL, field="MODEL")
        return LocalizationDatabase.open(path).model
    return read_model(path)


def reduce_points_command(args: argparse.Namespace) -> int:
    _validate(args)
    from app.core.pointcover import cell_visibility_matrix, min_point_cover, visibility_matrix
    from app.core.reduce import point_grid
    from app.core.sfm_io import select_points, submodel, write_colmap_model

    if args.write_db is not None:
        emit_json(_write_database(args), args.output)
        return 0
    model = load_model_input(args.model)
    if args.keep_images is not None:
        names = _read_image_list(args.keep_images)
        by_name = model.image_id_by_name()
        unknown = [name for name in names if name not in by_name]
        if unknown:
            raise InputError(
                f"{len(unknown)} image(s) are not in the model, e.g. {unknown[0]!r}",
                field="--keep-images",
            )
        model = submodel(model, [by_name[name] for name in names])
    visibility, _ = visibility_matrix(model)
    grid = point_grid(_params(args))
    cover = min_point_cover(
        visibility,
        min_points=args.min_points,
        method=args.method,
        weights=args.weights,
        slack=args.slack,
        cooccurrence=args.cooccurrence,
        cells=cell_visibility_matrix(model, grid) if grid > 1 else None,
        time_limit=args.time_limit,
        mip_gap=args.mip_gap,
        **(
            {}
            if args.max_cooccurrence_terms is None
            else {"max_cooccurrence_terms": args.max_cooccurrence_terms}
        ),
    )
    result = cover.to_dict(model.point_ids)
    result["model"] = str(args.model)
    if args.keep_images is not None:
        result["images_kept"] = model.num_images
    if args.write_model is not None:
        reduced = select_points(model, model.point_ids[cover.selected])
        try:
            write_colmap_model(reduced, args.write_model)
        except OSError as error:
            raise InputError(f"cannot write: {error.strerror}", field="--write-model") from error
        result["model_written"] = str(args.write_model)
    emit_json(result, args.output)
    return 0


def _write_database(args: argparse.Namespace) -> dict:
    """``DB_DIR --write-db OUT_DIR``: the service's reduction path, on the command line."""
    for option, value in (
        ("--keep-images", args.keep_images),
        ("--write-model", args.write_model),
        ("--max-cooccurrence-terms", args.max_cooccurrence_terms),
    ):
        if value is not None:
            raise InputError(
                "cannot be combined with --write-db (for keyframes first, run "
                "`slimloc reduce-images DB_DIR --write-db` and reduce that database)",
                field=option,
            )
    return write_reduced_database(
        args.model, args.write_db, kind="points", method=args.method, params=_params(args)
    )


def _params(args: argparse.Namespace) -> dict:
    """The reduction parameters of the command line, as the service takes them."""
    return {
        "min_points": args.min_points,
        "grid": args.grid,
        "weights": args.weights,
        "slack": args.slack,
        "cooccurrence": args.cooccurrence,
        "time_limit": args.time_limit,
        "mip_gap": args.mip_gap,
    }


def _validate(args: argparse.Namespace) -> None:
    if args.min_points < 1:
        raise InputError(f"must be >= 1, got {args.min_points}", field="--min-points")
    if args.slack is not None and not (math.isfinite(args.slack) and args.slack >= 0):
        raise InputError(f"LAMBDA must be >= 0, got {args.slack}", field="--slack")
    if not (math.isfinite(args.cooccurrence) and args.cooccurrence >= 0):
        raise InputError(f"W must be >= 0, got {args.cooccurrence}", field="--cooccurrence")
    if args.grid is not None:
        from app.core.pointcover import MAX_GRID

        if not 1 <= args.grid <= MAX_GRID:
            raise InputError(f"must be from 1 to {MAX_GRID}, got {args.grid}", field="--grid")
        if args.grid > 1 and args.cooccurrence:
            raise InputError(
                "cannot be combined with --cooccurrence, which counts point pairs per image: "
                "use --grid 1",
                field="--grid",
            )
    if not (args.time_limit > 0):
        raise InputError(f"must be > 0 seconds, got {args.time_limit}", field="--time-limit")
    if not (0 <= args.mip_gap < 1):
        raise InputError(f"must be in [0, 1), got {args.mip_gap}", field="--mip-gap")
    if not args.model.exists():
        raise InputError(f"{args.model} does not exist", field="MODEL")


def _read_image_list(path: Path) -> list[str]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InputError(f"{path}: cannot read: {error.strerror}", field="--keep-images") from error
    stripped = text.lstrip()
    if stripped.startswith("{") or stripped.startswith("["):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as error:
            raise InputError(
                f"{path}:{error.lineno}: invalid JSON: {error.msg}", field="--keep-images"
            ) from error
        names = data.get("selected") if isinstance(data, dict) else data
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise InputError(
                f"{path}: expected a JSON list of image names or an object with a "
                '"selected" list (the output of `slimloc reduce-images`)',
                field="--keep-images",
            )
        return names
    return [line.strip() for line in text.splitlines() if line.strip()]
