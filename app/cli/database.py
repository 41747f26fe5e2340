"""``--write-db``: the reduce commands' path from one database directory to a reduced one.

Both ``reduce-images DB_DIR`` and ``reduce-points DB_DIR`` go through
:func:`app.core.reduce.reduce_database`, the same function the service's reduction jobs run, so a
database reduced on the command line is the database the service would publish.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from app.core.errors import InputError

POINTS_NEED_A_MODEL = "point reduction needs its 3D points"
COVISIBILITY_NEEDS_A_MODEL = "the co-visibility graph counts the 3D points images share"


def require_model(database_dir: Path, *, needed_for: str, field: str) -> None:
    """Refuse, in the command line's words, a database directory indexed without ``--model``.

    The cores refuse it too, in words that fit every caller; here the remedy is the command
    that makes such a database: ``slimloc index --model``.
    """
    from app.core.database import read_manifest

    if not read_manifest(database_dir)["counts"].get("points"):
        raise InputError(
            f"{database_dir} has no SfM model, and {needed_for}: index the photos with "
            f"`slimloc index IMAGES_DIR --model MODEL_DIR --output {database_dir}`",
            field=field,
        )


def write_reduced_database(
    source: Path, output: Path, *, kind: str, method: str, params: dict[str, Any]
) -> dict[str, Any]:
    """Reduce database ``source`` into directory ``output``; the JSON to print.

    ``output`` is replaced atomically when it is a database (as ``slimloc index --output``
    does); another existing folder, or ``source`` itself, is refused. The answer is the core's
    summary (the fields ``reduce-images`` / ``reduce-points`` print for a graph or model) plus
    ``database`` (the written directory) and the database statistics ``before`` and ``after``.
    """
    from app.core.database import is_database_dir
    from app.core.reduce import reduce_database

    if not is_database_dir(source):
        raise InputError(
            f"{source} is not a database directory made by `slimloc index`; --write-db needs one",
            field="--write-db",
        )
    output = Path(output)
    if output.exists() and output.resolve() == Path(source).resolve():
        raise InputError(
            f"{output} is the database being reduced; give another directory", field="--write-db"
        )
    if kind == "points":
        require_model(source, needed_for=POINTS_NEED_A_MODEL, field="MODEL")
    if params.get("graph") == "covisibility":
        require_model(source, needed_for=COVISIBILITY_NEEDS_A_MODEL, field="--graph")
    try:
        statistics = reduce_database(source, output, kind=kind, method=method, params=params)
    except InputError as error:
        if error.field == "output":  # the core's name for the directory it writes
            raise InputError(error.message, field="--write-db") from error
        raise
    return {
        **statistics[kind],
        "database": str(output),
        "before": statistics["before"],
        "after": statistics["after"],
    }
