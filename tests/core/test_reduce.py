"""app.core.reduce: bad parameters are refused naming the field, before any work is done.

The reductions themselves run end to end (index, every kind and method, independent checks of
each published version) in tests/workers/test_core_jobs.py.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from app.core.errors import InputError
from app.core.reduce import reduce_database


@pytest.mark.parametrize(
    ("kind", "method", "params", "field"),
    [
        ("frames", "greedy", {}, "kind"),
        ("keyframes", "annealing", {}, "method"),
        ("points", "greedy", {"b": 3}, "params"),
        ("keyframes", "greedy", {"cover_number": 0}, "params.cover_number"),
        ("keyframes", "greedy", {"cover_number": True}, "params.cover_number"),
        ("points", "ilp", {"min_points": 2.5}, "params.min_points"),
        ("points", "ilp", {"time_limit": -1}, "params.time_limit"),
        ("points", "ilp", {"mip_gap": 1.0}, "params.mip_gap"),
        ("points", "ilp", {"cooccurrence": -0.1}, "params.cooccurrence"),
        ("points", "greedy", {"grid": 0}, "params.grid"),
        ("points", "greedy", {"grid": 9}, "params.grid"),
        ("points", "greedy", {"grid": 2.0}, "params.grid"),
        ("points", "ilp", {"grid": 2, "cooccurrence": 0.5}, "params.grid"),
    ],
)
def test_bad_parameters_name_their_field(
    tmp_path: Path, kind: str, method: str, params: dict, field: str
) -> None:
    missing = tmp_path / "no-database"
    with pytest.raises(InputError) as raised:
        reduce_database(missing, tmp_path / "out", kind=kind, method=method, params=params)
    assert raised.value.field == field
    assert not (tmp_path / "out").exists()


def test_a_folder_that_is_not_a_database_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError):
        reduce_database(tmp_path, tmp_path / "out", kind="keyframes", method="greedy")
    assert not (tmp_path / "out").exists()


def test_the_point_grid_defaults_to_spread_except_with_cooccurrence() -> None:
    from app.core.reduce import DEFAULT_GRID, point_grid

    assert point_grid({}) == DEFAULT_GRID == 3
    assert point_grid({"grid": None, "cooccurrence": 0.0}) == 3
    assert point_grid({"cooccurrence": 0.5}) == 1
    assert point_grid({"grid": 1}) == 1
    assert point_grid({"grid": 5}) == 5
