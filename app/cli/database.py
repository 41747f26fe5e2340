"""``--write-db``: the reduce commands' path from one database directory to a reduced one.

Both ``reduce-images DB_DIR`` and ``reduce-points DB_DIR`` go through
:func:`app.core.reduce.reduce_database`, the same function the service's reduction jobs run, so a
database reduced on the command line is the database the service would publish.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from app.core.errors import InputError


def write_reduced_database(
    source: Path, output: Path, *, kind: str, method: str, params: dict[str, Any]
) -> dict[str, Any]:
    """Reduce database ``source`` into the new directory ``output``; the JSON to print.

    The answer is the core's summary (the fields ``reduce-images`` / ``reduce-points`` print
    for a graph or model) plus ``database`` (the written directory) and the database statistics
    ``before`` and ``after``.
    """
    from app.core.database import is_database_dir
    from app.core.reduce import reduce_database

    if not is_database_dir(source):
        raise InputError(
            f"{source} is not a database directory made by `slimloc index`; --write-db needs one",
            field="--write-db",
        )
    output = Path(output)
    if output.exists():
        raise InputError(f"{output} already exists; give a new directory", field="--write-db")
    statistics = reduce_database(source, output, kind=kind, method=method, params=params)
    return {
        **statistics[kind],
        "database": str(output),
        "before": statistics["before"],
        "after": statistics["after"],
    }
