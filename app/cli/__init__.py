"""The ``slimloc`` command line: one sub-command module per area, one error convention.

Every sub-command module exposes ``register(subparsers)``, which adds its parsers and sets
``handler`` (a function taking the parsed namespace and returning an exit code). An
:class:`~app.core.errors.InputError` anywhere below becomes one line on stderr and exit code 2,
the same code argparse uses for a malformed command line. So does a setting of the environment
(or ``.env``) that :class:`app.config.Settings` refuses: one line per variable, naming it and
what it accepts.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from pydantic import ValidationError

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


def command_line_field(command: argparse.ArgumentParser, field: str | None) -> str | None:
    """The command line's name for the field an error names.

    The cores name fields as the API does (``cover_number``, ``output``, ``params.graph``);
    on the command line the same thing is the option ``--cover-number`` or the positional
    ``IMAGES_DIR``. A field the command has no option for (a file path, an option already) is
    kept as it is.
    """
    if not field:
        return field
    name = field.removeprefix("params.")
    option = "--" + name.replace("_", "-")
    for action in command._actions:
        if option in action.option_strings:
            return option
        if not action.option_strings and action.dest == name:
            return str(action.metavar or name.upper())
    return field


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except InputError as error:
        field = command_line_field(_command_parser(parser, args.command), error.field)
        where = f"{field}: " if field else ""
        print(f"slimloc {args.command}: error: {where}{error.message}", file=sys.stderr)
        return 2
    except ValidationError as error:
        if error.title != "Settings":
            raise
        for line in settings_errors(error):
            print(f"slimloc {args.command}: error: {line}", file=sys.stderr)
        return 2


def settings_errors(error: ValidationError) -> list[str]:
    """``VARIABLE: what it accepts (got 'value')`` for each setting ``error`` refuses; a check
    across settings (no single variable) keeps its own message."""
    lines = []
    for item in error.errors(include_url=False):
        message = str(item["msg"]).removeprefix("Value error, ")
        if item["loc"]:
            variable = str(item["loc"][0]).upper()
            lines.append(f"{variable}: {message} (got {item.get('input')!r})")
        else:
            lines.append(message)
    return lines


def _command_parser(parser: argparse.ArgumentParser, command: str) -> argparse.ArgumentParser:
    subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return subparsers.choices[command]


def run() -> None:
    """Console-script entry point."""
    sys.exit(main())
