"""The ``slimloc`` command line: one sub-command module per area, one error convention.

Every sub-command module exposes ``register(subparsers)``, which adds its parsers and sets
``handler`` (a function taking the parsed namespace and returning an exit code). An
:class:`~app.core.errors.InputError` anywhere below becomes one line on stderr and exit code 2,
the same code argparse uses for a malformed command line.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from app.core.errors import InputError

# Imported lazily so `slimloc reduce-images` does not pay for OpenCV, FastAPI or pycolmap.
_COMMAND_MODULES = (
    "app.cli.keyframes",  # reduce-images
    "app.cli.points",  # reduce-points
    "app.cli.localization",  # index, localize
    "app.cli.evaluation",  # evaluate
    "app.cli.service",  # serve, worker
    "app.cli.keys",  # keys, sweep
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="slimloc",
        description="Reduce image collections and SfM models to small location-recognition "
        "databases, and localize photos against them.",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module_name in _COMMAND_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as error:
            if error.name == module_name:
                continue
            raise
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except InputError as error:
        print(f"slimloc {args.command}: error: {error}", file=sys.stderr)
        return 2


def run() -> None:
    """Console-script entry point."""
    sys.exit(main())
