"""Markdown reports with embedded PNG plots for evaluations (``slimloc evaluate --report DIR``).

A report folder holds ``report.md`` and the PNGs it references by relative path, so it renders
on GitHub, in an IDE or after copying the folder elsewhere. Files are written to temporary names
and renamed, so a reader never sees a half-written report.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from app.core import plots
from app.core.atomic import write_text_atomic


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A GitHub-flavoured Markdown table; ``None`` renders as an en dash, floats with 3 digits."""

    def cell(value: object) -> str:
        if value is None:
            return "–"
        if isinstance(value, float):
            return f"{value:.3g}" if abs(value) < 1000 else f"{value:,.0f}"
        return str(value).replace("|", "\\|")

    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _slug(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", label).strip("_") or "database"


def _quartile_text(stats: dict | None, unit: str) -> str | None:
    if not stats:
        return None
    return f"{stats['median']:.3g} {unit} ({stats['q1']:.3g}–{stats['q3']:.3g})"


@dataclass
class EvaluatedDatabase:
    """One database's evaluation, as a report row: ``result`` is
    :func:`app.core.evaluation.evaluate_queries`'s dict, ``stats`` the database's ``stats()``.
    ``db_dir`` (and ``parent_dir``, the database it was reduced from) draw its preview."""

    label: str
    result: dict
    stats: dict = field(default_factory=dict)
    db_dir: Path | None = None
    parent_dir: Path | None = None


def summary_rows(runs: Sequence[EvaluatedDatabase]) -> list[list[object]]:
    rows = []
    for run in runs:
        r = run.result
        timing = (r.get("timing_ms") or {}).get("total") or {}
        rows.append(
            [
                run.label,
                run.stats.get("images"),
                run.stats.get("points"),
                _bytes_text(run.stats.get("bytes")),
                r["queries"],
                r["correctly_localized"],
                r["wrongly_localized"],
                r["not_localized"],
                r["registered"],
                _quartile_text(r.get("position_error"), "u"),
                _quartile_text(r.get("rotation_error_deg"), "°"),
                timing.get("p50"),
                timing.get("p90"),
            ]
        )
    return rows


SUMMARY_HEADERS = [
    "database",
    "images",
    "points",
    "size",
    "queries",
    "correct",
    "wrong",
    "none",
    "registered",
    "position error median (q1–q3)",
    "rotation error median (q1–q3)",
    "time p50 ms",
    "time p90 ms",
]


def _bytes_text(size: int | None) -> str | None:
    if size is None:
        return None
    for unit in ("B", "kB", "MB", "GB"):
        if size < 1000 or unit == "GB":
            return f"{size:.0f} {unit}" if unit == "B" else f"{size:.1f} {unit}"
        size /= 1000
    return None


def write_evaluation_report(
    report_dir: Path,
    runs: Sequence[EvaluatedDatabase],
    *,
    title: str = "slimloc evaluation",
    notes: Sequence[str] = (),
) -> Path:
    """Write ``report_dir/report.md`` with a summary table, the registered-queries-against-size
    plot, a preview per database (similarity graph with keyframes, point cloud from above) and
    per-query answers. Returns the path of ``report.md``."""
    report_dir = Path(report_dir)
    report_dir.mkdir(parents=True, exist_ok=True)
    lines = [f"# {title}", ""]
    lines += [f"{note}" for note in notes]
    if notes:
        lines.append("")
    lines += ["## Summary", "", markdown_table(SUMMARY_HEADERS, summary_rows(runs))]
    lines.append(
        "Position errors are in the ground truth's units after a similarity alignment of the "
        "database model onto it; registered = pose with at least "
        f"{runs[0].result.get('min_registered_inliers', 12) if runs else 12} inliers."
    )
    lines.append("")

    sized = [run for run in runs if run.stats.get("images") is not None]
    if sized:
        queries = runs[0].result["queries"]
        series = {
            "registered": [(run.stats["images"], run.result["registered"]) for run in sized],
            "correct place": [
                (run.stats["images"], run.result["correctly_localized"]) for run in sized
            ],
        }
        plots.plot_registered_vs_size(
            series,
            report_dir / "registered_vs_size.png",
            queries=queries,
            ylabel="queries",
            title="localized queries against database size",
        )
        lines += [
            "## Localized queries against database size",
            "",
            "![localized queries against database size](registered_vs_size.png)",
            "",
        ]

    for run in runs:
        if run.db_dir is None:
            continue
        name = f"preview_{_slug(run.label)}.png"
        plots.render_database_preview(run.db_dir, report_dir / name, parent_dir=run.parent_dir)
        lines += [f"## Database `{run.label}`", "", f"![{run.label}]({name})", ""]

    for run in runs:
        lines += [f"## Queries against `{run.label}`", ""]
        rows = [
            [
                q["image"],
                q["expected_location"],
                q["location"],
                q["outcome"],
                q["pose_inliers"] or None,
                q["position_error"],
                q["rotation_error_deg"],
                (q.get("timing_ms") or {}).get("total"),
            ]
            for q in run.result["per_query"]
        ]
        lines.append(
            markdown_table(
                [
                    "query",
                    "expected",
                    "answer",
                    "outcome",
                    "pose inliers",
                    "position error",
                    "rotation error °",
                    "time ms",
                ],
                rows,
            )
        )
    return write_text_atomic(report_dir / "report.md", "\n".join(lines))
