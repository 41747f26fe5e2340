"""Reduce a localization database: keyframes (Havlena et al.), points (Park et al.), or both.

One function shared by the reduction jobs of the service and anyone holding a database
directory. ``kind``:

- ``"keyframes"``: the database's image graph, thresholded, is covered by a (connected)
  dominating set of images -- Sec. 3 of Havlena et al. -- and the subset database keeps those
  images and the submodel they see (Sec. 3.4). ``params["graph"]`` picks the graph: ``"tfidf"``
  (default, the paper's Sec. 2.3 retrieval similarity, threshold in [0, 1]) or
  ``"covisibility"`` (points shared in the database's SfM model, threshold in points).
- ``"points"``: the images x points visibility matrix of the database's SfM model is covered so
  that every image still sees ``min_points`` kept points -- Eq. (2)-(5) of Park et al. -- spread
  over its ``grid`` x ``grid`` cells (:data:`DEFAULT_GRID`; 1 is the paper's problem,
  :mod:`app.core.pointcover`), and the subset keeps those points.
- ``"both"``: keyframes first, then the points of the keyframes' submodel.

``method`` is ``"greedy"``, ``"ilp"`` (HiGHS with ``time_limit`` and ``mip_gap``) or
``"exact"`` (the ILP proved optimal: for keyframes the exact connected dominating set search of
the keyframes core, for points the ILP with a zero gap and no time limit unless one is given).
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from app.core.errors import InputError

KINDS = ("keyframes", "points", "both")
METHODS = ("greedy", "ilp", "exact")
# The keyframes' image graph: tf-idf similarity (Havlena et al. Sec. 2.3) or shared 3D points of
# the database's SfM model (the verified co-location that tf-idf stands in for).
GRAPHS = ("tfidf", "covisibility")
PARAMS = (
    "graph",
    "cover_number",
    "threshold",
    "connect",
    "min_points",
    "grid",
    "weights",
    "slack",
    "cooccurrence",
    "time_limit",
    "mip_gap",
)

# Spread cells per image side of a point reduction: at 12.4 % of the points 3 x 3 kept 195 of the
# full database's 196 accurate poses, the images alone (1, Park et al.) 177 (docs/pointcover.md,
# "Spread"). Eq. (4) counts per image, so with a co-occurrence weight the default is 1.
DEFAULT_GRID = 3

ShouldStop = Callable[[], bool] | None
Progress = Callable[[float, str], None] | None


def _scaled(progress: Progress, start: float, end: float, prefix: str) -> Progress:
    if progress is None:
        return None

    def report(fraction: float, stage: str) -> None:
        progress(start + (end - start) * min(max(fraction, 0.0), 1.0), f"{prefix}: {stage}")

    return report


def _check_params(kind: str, method: str, params: Mapping[str, Any]) -> None:
    if kind not in KINDS:
        raise InputError(f"unknown kind {kind!r}; accepted: {', '.join(KINDS)}", field="kind")
    if method not in METHODS:
        raise InputError(
            f"unknown method {method!r}; accepted: {', '.join(METHODS)}", field="method"
        )
    unknown = sorted(set(params) - set(PARAMS))
    if unknown:
        raise InputError(
            f"unknown parameter(s) {', '.join(unknown)}; accepted: {', '.join(PARAMS)}",
            field="params",
        )
    graph = params.get("graph", "tfidf")
    if graph not in GRAPHS:
        raise InputError(
            f"unknown graph {graph!r}; accepted: {', '.join(GRAPHS)}", field="params.graph"
        )
    cover_number = params.get("cover_number", 1)
    if not isinstance(cover_number, int) or isinstance(cover_number, bool) or cover_number < 1:
        raise InputError("must be an integer >= 1", field="params.cover_number")
    min_points = params.get("min_points", 20)
    if not isinstance(min_points, int) or isinstance(min_points, bool) or min_points < 1:
        raise InputError("must be an integer >= 1", field="params.min_points")
    for name in ("time_limit", "threshold", "slack"):
        value = params.get(name)
        if value is not None and (not isinstance(value, int | float) or value < 0):
            raise InputError("must be a number >= 0", field=f"params.{name}")
    mip_gap = params.get("mip_gap", 1e-4)
    if not isinstance(mip_gap, int | float) or not 0 <= mip_gap < 1:
        raise InputError("must be a number in [0, 1)", field="params.mip_gap")
    cooccurrence = params.get("cooccurrence", 0.0)
    if not isinstance(cooccurrence, int | float) or cooccurrence < 0:
        raise InputError("must be a number >= 0", field="params.cooccurrence")
    grid = params.get("grid")
    if grid is not None:
        from app.core.pointcover import MAX_GRID

        if not isinstance(grid, int) or isinstance(grid, bool) or not 1 <= grid <= MAX_GRID:
            raise InputError(f"must be an integer from 1 to {MAX_GRID}", field="params.grid")
        if grid > 1 and cooccurrence:
            raise InputError(
                "the co-occurrence term (Eq. (4)) counts point pairs per image and cannot be "
                "combined with spread cells: use grid 1 with cooccurrence",
                field="params.grid",
            )


def point_grid(params: Mapping[str, Any]) -> int:
    """The spread grid of a point reduction: ``params["grid"]``, else :data:`DEFAULT_GRID`
    (1 with a co-occurrence weight, which Eq. (4) defines per image)."""
    grid = params.get("grid")
    if grid is not None:
        return int(grid)
    return 1 if params.get("cooccurrence") else DEFAULT_GRID


def _reduce_keyframes(
    database: Any,
    output: Path,
    method: str,
    params: Mapping[str, Any],
    provenance: dict[str, Any],
    should_stop: ShouldStop,
    progress: Progress,
) -> dict[str, Any]:
    from app.core.graph import DEFAULT_THRESHOLD_QUANTILE
    from app.core.keyframes import select_keyframes

    threshold = params.get("threshold")
    graph, threshold_used = database.keyframe_graph(
        graph=params.get("graph", "tfidf"),
        threshold=None if threshold is None else float(threshold),
    )
    selection = select_keyframes(
        graph,
        cover_number=int(params.get("cover_number", 1)),
        method=method,
        connect=bool(params.get("connect", True)),
        time_limit=params.get("time_limit"),
        mip_gap=float(params.get("mip_gap", 1e-4)),
        should_stop=should_stop,
        progress=progress,
    )
    # Havlena et al. drop the vertices no keyframe can cover (fewer than b neighbours, Sec. 2.3):
    # in an SfM collection they are photos nothing registers to. In a localization database such
    # an image is the only one that shows its part of the place, and dropping it loses every
    # query of that view (thresholding the graph isolates exactly the distinctive images), so a
    # database reduction keeps it as its own keyframe.
    keep = [*selection.selected, *selection.removed]
    database.write_subset(output, keep_images=keep, provenance=provenance)
    return {
        **selection.to_dict(),
        "kept_images": len(keep),
        "kept_uncoverable": len(selection.removed),
        "threshold": threshold_used,
        "threshold_source": (
            "given"
            if threshold is not None
            else f"default: {DEFAULT_THRESHOLD_QUANTILE:.0%} quantile of the edge weights"
        ),
    }


def _reduce_points(
    database: Any,
    output: Path,
    method: str,
    params: Mapping[str, Any],
    provenance: dict[str, Any],
    should_stop: ShouldStop,
    progress: Progress,
) -> dict[str, Any]:
    from app.core.pointcover import cell_visibility_matrix, min_point_cover, visibility_matrix

    if database.model is None:
        raise InputError(
            "the database has no SfM model, and point reduction needs its 3D points",
            field="kind",
        )
    visibility, _image_ids = visibility_matrix(database.model)
    grid = point_grid(params)
    cells = cell_visibility_matrix(database.model, grid) if grid > 1 else None
    mip_gap = float(params.get("mip_gap", 1e-4))
    if method == "exact":
        mip_gap = 0.0
    cover = min_point_cover(
        visibility,
        min_points=int(params.get("min_points", 20)),
        method="greedy" if method == "greedy" else "ilp",
        weights=params.get("weights", "uniform"),
        slack=params.get("slack"),
        cooccurrence=float(params.get("cooccurrence", 0.0)),
        cells=cells,
        time_limit=params.get("time_limit"),
        mip_gap=mip_gap,
        should_stop=should_stop,
        progress=progress,
    )
    point_ids = database.model.point_ids
    keep = [int(point_ids[column]) for column in cover.selected]
    database.write_subset(output, keep_point_ids=keep, provenance=provenance)
    return cover.to_dict(point_ids)


def _bound_and_optimality(summary: Mapping[str, Any]) -> tuple[Any, Any]:
    return summary.get("lower_bound"), summary.get("optimal")


def reduce_database(
    source: Path,
    output: Path,
    *,
    kind: str,
    method: str = "greedy",
    params: Mapping[str, Any] | None = None,
    should_stop: ShouldStop = None,
    progress: Progress = None,
) -> dict[str, Any]:
    """Write the reduction of database directory ``source`` to the new directory ``output``.

    Returns the statistics recorded with the published version::

        {"kind", "method", "params", "before": stats, "after": stats,
         "lower_bound", "optimal", "runtime_s",
         "keyframes": KeyframeSelection.to_dict() (keyframes, both),
         "points": PointCover.to_dict() (points, both)}

    where ``stats`` is ``LocalizationDatabase.stats()`` (images, points, places, bytes) and
    ``lower_bound``/``optimal`` are the solver's certificate of the last stage. Raises
    :class:`InputError` naming the field for bad parameters.
    """
    params = dict(params or {})
    _check_params(kind, method, params)
    from app.core.database import LocalizationDatabase

    started = time.perf_counter()
    database = LocalizationDatabase.open(Path(source))
    provenance = {"source": str(source), "kind": kind, "method": method, "params": params}
    statistics: dict[str, Any] = {
        "kind": kind,
        "method": method,
        "params": params,
        "before": database.stats(),
    }
    output = Path(output)
    if kind == "keyframes":
        summary = _reduce_keyframes(
            database, output, method, params, provenance, should_stop, progress
        )
        statistics["keyframes"] = summary
    elif kind == "points":
        summary = _reduce_points(
            database, output, method, params, provenance, should_stop, progress
        )
        statistics["points"] = summary
    else:
        intermediate_root = Path(tempfile.mkdtemp(dir=output.parent, prefix=".keyframes-"))
        try:
            intermediate = intermediate_root / "database"
            statistics["keyframes"] = _reduce_keyframes(
                database,
                intermediate,
                method,
                params,
                provenance,
                should_stop,
                _scaled(progress, 0.0, 0.5, "keyframes"),
            )
            keyframes_db = LocalizationDatabase.open(intermediate)
            statistics["after_keyframes"] = keyframes_db.stats()
            summary = _reduce_points(
                keyframes_db,
                output,
                method,
                params,
                provenance,
                should_stop,
                _scaled(progress, 0.5, 1.0, "points"),
            )
            statistics["points"] = summary
        finally:
            shutil.rmtree(intermediate_root, ignore_errors=True)
    statistics["lower_bound"], statistics["optimal"] = _bound_and_optimality(summary)
    statistics["after"] = LocalizationDatabase.open(output).stats()
    statistics["runtime_s"] = round(time.perf_counter() - started, 3)
    if progress is not None:
        progress(1.0, "done")
    return statistics
