"""PNG plots of reductions and evaluations (matplotlib, Agg canvas, no global pyplot state).

- :func:`plot_similarity_graph`: the image-similarity graph with the keyframes marked
  (Havlena et al. Fig. 1/2 as a picture of a real database);
- :func:`plot_point_cloud_top_view`: the point cloud seen from above with the kept points
  (Park et al. Fig. 5);
- :func:`plot_registered_vs_size`: registered (or correctly localized) queries against database
  size, one line per method (Havlena Tables 1-2 and Park Tables 1-2 as a curve);
- :func:`render_database_preview`: the preview of one database version served by the API.

Figures are built on :class:`matplotlib.figure.Figure` with an Agg canvas so that concurrent
requests in one process never share pyplot's global figure state. Every writer writes to a
temporary file in the target folder and renames it into place.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from app.core.atomic import atomic_file

_KEYFRAME_COLOUR = "#d62728"
_OTHER_COLOUR = "#7f7f7f"
_KEPT_COLOUR = "#1f77b4"
#: Above this many edges only a random sample is drawn: the picture does not change, the time does.
_MAX_DRAWN_EDGES = 20_000
#: Above this many vertices per component the force-directed refinement is skipped.
_MAX_FORCE_VERTICES = 1_500
_MAX_DRAWN_POINTS = 200_000


# --------------------------------------------------------------------------------------------
# Layout


def _spectral_layout(adjacency: sp.csr_matrix) -> np.ndarray:
    """``(n, 2)`` coordinates of a connected graph from the 2nd and 3rd eigenvectors of its
    normalized Laplacian (unit edge weights: the picture shows topology, not similarity)."""
    n = adjacency.shape[0]
    if n == 1:
        return np.zeros((1, 2))
    if n == 2:
        return np.array([[-1.0, 0.0], [1.0, 0.0]])
    binary = (adjacency > 0).astype(np.float64)
    laplacian = csgraph.laplacian(binary, normed=True)
    if n <= 2_000:
        _, vectors = np.linalg.eigh(laplacian.toarray())
        coords = vectors[:, 1:3]
    else:
        from scipy.sparse.linalg import eigsh

        # Shift so the smallest eigenvalues of L become the largest of (2I - L): fast Lanczos.
        shifted = sp.identity(n, format="csr") * 2.0 - laplacian
        _, vectors = eigsh(shifted, k=3, which="LA", tol=1e-4, v0=np.ones(n))
        coords = vectors[:, :2]
    if coords.shape[1] < 2:
        coords = np.column_stack([coords[:, 0], np.zeros(n)])
    return coords


def _force_refine(coords: np.ndarray, adjacency: sp.csr_matrix, iterations: int = 60) -> np.ndarray:
    """Fruchterman-Reingold steps from a spectral start (spectral layouts bunch dense clusters)."""
    n = coords.shape[0]
    if n < 3 or n > _MAX_FORCE_VERTICES:
        return coords
    rows, cols = sp.triu(adjacency, k=1).nonzero()
    position = coords - coords.mean(axis=0)
    scale = np.abs(position).max() or 1.0
    position = position / scale
    k = 1.0 / np.sqrt(n)
    temperature = 0.1
    for _ in range(iterations):
        delta = position[:, None, :] - position[None, :, :]
        distance = np.maximum(np.linalg.norm(delta, axis=2), 1e-4)
        displacement = (delta * (k * k / distance**2)[:, :, None]).sum(axis=1)
        edge_delta = position[rows] - position[cols]
        edge_distance = np.maximum(np.linalg.norm(edge_delta, axis=1), 1e-4)
        attraction = edge_delta * (edge_distance / k)[:, None]
        np.add.at(displacement, rows, -attraction)
        np.add.at(displacement, cols, attraction)
        length = np.maximum(np.linalg.norm(displacement, axis=1), 1e-9)
        position += displacement / length[:, None] * np.minimum(length, temperature)[:, None]
        temperature *= 0.95
    return position


def graph_layout(
    adjacency: sp.spmatrix, *, groups: Sequence[str] | None = None, seed: int = 0
) -> np.ndarray:
    """``(n, 2)`` positions for an undirected graph: a spectral layout per connected component,
    refined by force-directed steps, components packed side by side, largest first.

    With ``groups`` (``(n,)`` labels, e.g. the place of each image) the components of one group
    are packed together in rows of their own, the largest group at the top, so that a group's
    vertices form one block that :func:`group_label_anchors` can name."""
    adjacency = sp.csr_matrix(adjacency)
    n = adjacency.shape[0]
    positions = np.zeros((n, 2))
    if n == 0:
        return positions
    n_components, labels = csgraph.connected_components(adjacency, directed=False)
    members = [np.flatnonzero(labels == c) for c in range(n_components)]
    members.sort(key=len, reverse=True)
    group_of = np.zeros(n, dtype=np.int64)
    if groups is not None:
        names = np.asarray(list(groups), dtype=object)
        order = sorted(set(names), key=lambda g: (-int((names == g).sum()), str(g)))
        rank = {g: k for k, g in enumerate(order)}
        group_of = np.array([rank[g] for g in names], dtype=np.int64)
    # Stable sort by group: within a group the components stay largest first.
    members.sort(key=lambda vertices: group_of[vertices[0]])
    rng = np.random.default_rng(seed)
    cursor_x = cursor_y = row_height = 0.0
    current_group = None
    row_width = 1.0
    for vertices in members:
        group = group_of[vertices[0]]
        if group != current_group:
            if current_group is not None:
                # A group starts a new row below the previous one, with room for its label.
                cursor_x, cursor_y, row_height = 0.0, cursor_y - row_height - 1.2, 0.0
            current_group = group
            row_width = max(1.0, np.sqrt((group_of == group).sum()) * 1.6)
        sub = adjacency[vertices][:, vertices]
        coords = _force_refine(_spectral_layout(sub), sub)
        coords = coords + rng.normal(scale=1e-6, size=coords.shape)
        coords = coords - coords.min(axis=0)
        extent = coords.max() or 1.0
        size = np.sqrt(len(vertices))
        coords = coords / extent * size
        if cursor_x > 0 and cursor_x + size > row_width:
            cursor_x, cursor_y = 0.0, cursor_y - row_height - 0.6
            row_height = 0.0
        # Rows grow downwards: a block's top edge is its cursor_y.
        positions[vertices] = coords + [cursor_x, cursor_y - size]
        cursor_x += size + 0.6
        row_height = max(row_height, size)
    return positions


def group_label_anchors(
    positions: np.ndarray, groups: Sequence[str]
) -> dict[str, tuple[float, float]]:
    """Top-left corner ``(x, y)`` of the bounding box of each group's vertices."""
    names = np.asarray(list(groups), dtype=object)
    anchors = {}
    for group in dict.fromkeys(names.tolist()):
        block = positions[names == group]
        anchors[str(group)] = (float(block[:, 0].min()), float(block[:, 1].max()))
    return anchors


# --------------------------------------------------------------------------------------------
# Figures


def _save(figure: Figure, out_png: Path) -> Path:
    out_png = Path(out_png)
    FigureCanvasAgg(figure)
    with atomic_file(out_png) as stream:
        # A tight box: equal-aspect panels would otherwise leave wide white bands.
        figure.savefig(stream, format="png", dpi=figure.dpi, bbox_inches="tight", pad_inches=0.08)
    return out_png


def draw_similarity_graph(
    axes,
    adjacency: sp.spmatrix,
    keyframes: np.ndarray | None = None,
    *,
    title: str | None = None,
    groups: Sequence[str] | None = None,
    keyframe_label: str = "keyframes",
) -> None:
    """Draw the graph on ``axes``; ``keyframes`` is a boolean mask ``(n,)`` or index array,
    named ``keyframe_label`` in the legend.

    ``groups`` (``(n,)``, the place of each image) packs each place's images into one block
    named by its place and its count of images (and keyframes, when marked)."""
    adjacency = sp.csr_matrix(adjacency)
    n = adjacency.shape[0]
    mask = np.zeros(n, dtype=bool)
    if keyframes is not None:
        keyframes = np.asarray(keyframes)
        if keyframes.dtype == bool:
            mask = keyframes.copy()
        else:
            mask[keyframes.astype(np.int64)] = True
    positions = graph_layout(adjacency, groups=groups)
    rows, cols = sp.triu(adjacency, k=1).nonzero()
    if rows.size > _MAX_DRAWN_EDGES:
        pick = np.random.default_rng(0).choice(rows.size, _MAX_DRAWN_EDGES, replace=False)
        rows, cols = rows[pick], cols[pick]
    segments = np.stack([positions[rows], positions[cols]], axis=1)
    both = mask[rows] & mask[cols]
    axes.add_collection(
        LineCollection(segments[~both], colors=_OTHER_COLOUR, linewidths=0.4, alpha=0.35)
    )
    axes.add_collection(
        LineCollection(segments[both], colors=_KEYFRAME_COLOUR, linewidths=1.0, alpha=0.8)
    )
    marker = max(4.0, 40.0 / np.sqrt(max(n, 1)))
    axes.scatter(
        *positions[~mask].T,
        s=marker**2 / 4,
        c=_OTHER_COLOUR,
        zorder=3,
        label=f"{'other ' if keyframes is not None else ''}images ({int((~mask).sum())})",
    )
    if keyframes is not None:
        axes.scatter(
            *positions[mask].T,
            s=marker**2,
            c=_KEYFRAME_COLOUR,
            edgecolors="black",
            linewidths=0.4,
            zorder=4,
            label=f"{keyframe_label} ({int(mask.sum())})",
        )
    if groups is not None and n:
        names = np.asarray(list(groups), dtype=object)
        for place, (x, y) in group_label_anchors(positions, groups).items():
            in_place = names == place
            count = f"{int(in_place.sum())} images"
            if keyframes is not None:
                count = f"{int(mask[in_place].sum())} of {count}"
            axes.annotate(
                f"{place} ({count})",
                (x, y),
                xytext=(0, 6),
                textcoords="offset points",
                fontsize=9,
                fontweight="bold",
                va="bottom",
                ha="left",
            )
    axes.set_aspect("equal", adjustable="datalim")
    axes.autoscale()
    # Head room for the place names above the top block.
    axes.margins(0.06, 0.12)
    axes.set_xticks([])
    axes.set_yticks([])
    axes.set_title(title or f"similarity graph: {n} images, {int(adjacency.nnz // 2)} edges")
    axes.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2, fontsize=8, frameon=False)


def plot_similarity_graph(
    adjacency: sp.spmatrix,
    out_png: Path,
    *,
    keyframes: np.ndarray | None = None,
    title: str | None = None,
    groups: Sequence[str] | None = None,
) -> Path:
    """PNG of the similarity graph ``(n, n)`` with ``keyframes`` (mask or indices) marked."""
    figure = Figure(figsize=(7, 6), dpi=100, layout="constrained")
    draw_similarity_graph(figure.add_subplot(), adjacency, keyframes, title=title, groups=groups)
    return _save(figure, out_png)


def top_view_basis(camera_up: np.ndarray | None, xyz: np.ndarray) -> np.ndarray:
    """``(2, 3)`` orthonormal rows spanning the ground plane.

    The up direction is the mean of the cameras' up vectors when known (photographers hold
    cameras roughly upright), else the direction of least spread of the points."""
    if camera_up is not None and np.linalg.norm(camera_up) > 1e-9:
        up = np.asarray(camera_up, np.float64) / np.linalg.norm(camera_up)
    else:
        centred = xyz - xyz.mean(axis=0)
        up = np.linalg.svd(centred[:: max(1, len(centred) // 20000)], full_matrices=False)[2][2]
    helper = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(up, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    return np.stack([e1, e2])


#: Ground-plane axes of the top view: SfM reconstructions have no metric scale of their own.
TOP_VIEW_XLABEL = "ground plane, axis 1 (SfM model units)"
TOP_VIEW_YLABEL = "ground plane, axis 2 (SfM model units)"


def draw_point_cloud_top_view(
    axes,
    xyz: np.ndarray,
    *,
    kept: np.ndarray | None = None,
    camera_centres: np.ndarray | None = None,
    camera_up: np.ndarray | None = None,
    title: str | None = None,
    input_points: np.ndarray | None = None,
    camera_label: str = "cameras",
) -> None:
    """Points ``(P, 3)`` from above, ``kept`` ``(P,)`` bool drawn in colour, cameras ``(F, 3)``.

    ``input_points`` ``(P,)`` bool marks the points the point reduction started from (for a
    keyframes-then-points reduction: the points the keyframes see); the others are drawn
    fainter still, so each colour of the legend counts one kind of point."""
    xyz = np.asarray(xyz, dtype=np.float64)
    if xyz.size == 0:
        axes.set_title(title or "no 3D points")
        return
    basis = top_view_basis(camera_up, xyz)
    flat = xyz @ basis.T
    kept_mask = np.ones(len(xyz), dtype=bool) if kept is None else np.asarray(kept, dtype=bool)
    input_mask = (
        np.ones(len(xyz), dtype=bool) if input_points is None else np.asarray(input_points, bool)
    )
    rng = np.random.default_rng(0)

    def sample(indices: np.ndarray) -> np.ndarray:
        if indices.size <= _MAX_DRAWN_POINTS:
            return indices
        return rng.choice(indices, _MAX_DRAWN_POINTS, replace=False)

    unseen = sample(np.flatnonzero(~input_mask & ~kept_mask))
    dropped_count = int((input_mask & ~kept_mask).sum())
    dropped = sample(np.flatnonzero(input_mask & ~kept_mask))
    kept_idx = sample(np.flatnonzero(kept_mask))
    if unseen.size:
        axes.scatter(
            *flat[unseen].T,
            s=0.4,
            c="#e3e3e3",
            linewidths=0,
            label=f"not seen by the keyframes ({int((~input_mask & ~kept_mask).sum())})",
        )
    if dropped.size:
        axes.scatter(
            *flat[dropped].T,
            s=0.5,
            c="#a9a9a9",
            linewidths=0,
            label=f"removed by the point reduction ({int(dropped_count)})",
        )
    axes.scatter(
        *flat[kept_idx].T,
        s=1.5,
        c=_KEPT_COLOUR,
        linewidths=0,
        label=f"{'kept ' if kept is not None else ''}points ({int(kept_mask.sum())})",
    )
    if camera_centres is not None and len(camera_centres):
        cams = np.asarray(camera_centres, dtype=np.float64) @ basis.T
        axes.scatter(
            *cams.T,
            s=18,
            c=_KEYFRAME_COLOUR,
            marker="^",
            edgecolors="black",
            linewidths=0.3,
            zorder=4,
            label=f"{camera_label} ({len(cams)})",
        )
    # Robust limits: a few far-away points from SfM would otherwise shrink the picture; the
    # cameras are always inside.
    low, high = np.percentile(flat, [1, 99], axis=0)
    if camera_centres is not None and len(camera_centres):
        low, high = np.minimum(low, cams.min(axis=0)), np.maximum(high, cams.max(axis=0))
    margin = (high - low) * 0.08 + 1e-9
    # As data limits, not fixed view limits: the equal aspect then widens one side to fill the
    # panel instead of shrinking the panel (white bands).
    axes.dataLim.set_points(np.array([low - margin, high + margin]))
    axes.set_xmargin(0)
    axes.set_ymargin(0)
    axes.autoscale_view()
    axes.set_aspect("equal", adjustable="datalim")
    axes.set_xlabel(TOP_VIEW_XLABEL, fontsize=8)
    axes.set_ylabel(TOP_VIEW_YLABEL, fontsize=8)
    axes.tick_params(labelsize=7)
    axes.grid(alpha=0.25, linewidth=0.5)
    axes.set_title(title or f"point cloud from above: {int(kept_mask.sum())} of {len(xyz)} kept")
    legend = axes.legend(
        loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=2, fontsize=8, frameon=False
    )
    for handle in legend.legend_handles:
        handle.set_sizes([20])


def model_top_view_inputs(model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(xyz (P,3), camera_centres (F,3), camera_up (3,))`` of an SfmModel-like object."""
    from app.core.evaluation import camera_center, qvec_to_rotation

    centres, ups = [], []
    for image in model.images.values():
        R = qvec_to_rotation(image.qvec)
        centres.append(camera_center(image.qvec, image.tvec))
        ups.append(-R[1])  # COLMAP's camera y axis points down in the image
    centres_arr = np.array(centres).reshape(-1, 3)
    up = np.mean(ups, axis=0) if ups else None
    return np.asarray(model.xyz, dtype=np.float64), centres_arr, up


def plot_point_cloud_top_view(
    xyz: np.ndarray,
    out_png: Path,
    *,
    kept: np.ndarray | None = None,
    camera_centres: np.ndarray | None = None,
    camera_up: np.ndarray | None = None,
    title: str | None = None,
) -> Path:
    """PNG of :func:`draw_point_cloud_top_view`."""
    figure = Figure(figsize=(7, 6), dpi=100, layout="constrained")
    draw_point_cloud_top_view(
        figure.add_subplot(),
        xyz,
        kept=kept,
        camera_centres=camera_centres,
        camera_up=camera_up,
        title=title,
    )
    return _save(figure, out_png)


def plot_registered_vs_size(
    series: Mapping[str, Sequence[tuple[float, float]]],
    out_png: Path,
    *,
    queries: int | None = None,
    full: tuple[float, float] | None = None,
    xlabel: str = "database size (images)",
    ylabel: str = "registered queries",
    title: str | None = None,
) -> Path:
    """One line per method of ``(size, count)`` pairs; ``full`` marks the unreduced database and
    ``queries`` the number of queries (the best possible count)."""
    figure = Figure(figsize=(6.5, 4.5), dpi=100, layout="constrained")
    axes = figure.add_subplot()
    markers = "osD^v<>p*h"
    for index, (method, pairs) in enumerate(series.items()):
        pts = sorted((float(x), float(y)) for x, y in pairs)
        if not pts:
            continue
        xs, ys = zip(*pts, strict=True)
        axes.plot(xs, ys, marker=markers[index % len(markers)], label=method)
    if full is not None:
        axes.scatter(
            [full[0]], [full[1]], marker="*", s=160, c="black", zorder=5, label="full database"
        )
    if queries is not None:
        axes.axhline(
            queries, color="grey", linestyle=":", linewidth=1, label=f"all queries ({queries})"
        )
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    axes.set_ylim(bottom=0)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8)
    axes.set_title(title or f"{ylabel} against {xlabel}")
    return _save(figure, out_png)


def plot_grouped_bars(
    groups: Sequence[str],
    values: Mapping[str, Sequence[float]],
    out_png: Path,
    *,
    ylabel: str,
    title: str,
) -> Path:
    """Bars ``values[series][i]`` for each group ``groups[i]`` (Havlena Fig. 5 style)."""
    figure = Figure(
        figsize=(min(14.0, max(6.5, 0.2 * len(groups) * max(1, len(values)))), 4.5),
        dpi=100,
        layout="constrained",
    )
    axes = figure.add_subplot()
    width = 0.8 / max(1, len(values))
    x = np.arange(len(groups))
    for index, (name, heights) in enumerate(values.items()):
        axes.bar(x + (index - (len(values) - 1) / 2) * width, heights, width, label=name)
    axes.set_xticks(x, groups, rotation=45, ha="right", fontsize=8)
    axes.set_ylabel(ylabel)
    axes.set_title(title)
    axes.grid(axis="y", alpha=0.3)
    axes.legend(fontsize=8)
    return _save(figure, out_png)


# --------------------------------------------------------------------------------------------
# Database previews


def _reduction_params(database) -> dict:
    """The parameters of the reduction that made ``database`` (its provenance), or {}."""
    return (database.manifest.get("provenance") or {}).get("params") or {}


def _display_threshold(database, base, covisibility_graph=None) -> float | None:
    """The threshold of the reduction that made ``database`` (its provenance), else the median
    edge weight of ``base``'s graph (``covisibility_graph`` when given, else the stored
    similarities): the full stored graph (top-N neighbours per image) is nearly complete and
    would draw as one hairball."""
    threshold = _reduction_params(database).get("threshold")
    if threshold is not None:
        return float(threshold)
    if covisibility_graph is not None:
        weights = covisibility_graph.adjacency.data
        return float(np.median(weights)) if weights.size else None
    quantiles = (base.manifest.get("graph") or {}).get("similarity_quantiles") or {}
    return quantiles.get("q50")


def _largest_place(model, locations_by_name: dict[str, str]) -> tuple[str | None, np.ndarray]:
    """(place, (P,) bool mask of its points) for the place with the most points: places of a
    multi-place database have unrelated SfM frames, so only one can be drawn meaningfully."""
    places = {locations_by_name.get(image.name) for image in model.images.values()}
    if len(places) <= 1:
        return next(iter(places), None), np.ones(model.num_points, dtype=bool)
    place_of_image = {
        image_id: locations_by_name.get(image.name) for image_id, image in model.images.items()
    }
    obs_place = np.array([place_of_image[int(i)] for i in model.obs_image_id], dtype=object)
    best, best_mask = None, np.zeros(model.num_points, dtype=bool)
    for place in sorted(p for p in places if p is not None):
        mask = np.zeros(model.num_points, dtype=bool)
        mask[np.asarray(model.obs_point)[obs_place == place]] = True
        if mask.sum() > best_mask.sum():
            best, best_mask = place, mask
    return best, best_mask


@dataclass(frozen=True)
class TopViewPoints:
    """The points the preview's top view counts, as masks over the drawn place's points of the
    source model: ``input`` the point reduction started from (for keyframes: the points of the
    keyframes' submodel, Havlena et al. Sec. 3.4), ``kept`` those of the version."""

    place: str | None
    input: np.ndarray
    kept: np.ndarray
    images_reduced: bool

    def title(self) -> str:
        """What the counts count: "of the N the keyframes see", never of the whole dataset."""
        where = f"{self.place} from above" if self.place else "point cloud from above"
        total, seen, kept = len(self.input), int(self.input.sum()), int(self.kept.sum())
        if not self.images_reduced:
            return f"{where}\n{kept} of {total} points kept"
        if kept == seen:
            return f"{where}\nthe keyframes see {kept} of {total} points"
        return f"{where}\n{kept} points kept of the {seen} the keyframes see ({total} in all)"


def top_view_points(base, database, *, place: str | None, in_place: np.ndarray) -> TopViewPoints:
    """:class:`TopViewPoints` of ``database`` reduced from ``base`` (both opened databases with
    models); ``in_place`` ``(P,)`` bool selects the drawn place's points of ``base.model``."""
    from app.core.sfm_io import submodel

    model = base.model
    point_ids = np.asarray(model.point_ids)
    kept_names = set(database.image_names)
    images_reduced = len(kept_names) < len(base.image_names)
    input_mask = np.ones(len(point_ids), dtype=bool)
    if images_reduced:
        seen = submodel(
            model, [iid for iid, image in model.images.items() if image.name in kept_names]
        )
        input_mask = np.isin(point_ids, np.asarray(seen.point_ids))
    kept_ids = np.asarray(database.model.point_ids) if database.model is not None else []
    kept_mask = np.isin(point_ids, kept_ids)
    return TopViewPoints(place, input_mask[in_place], kept_mask[in_place], images_reduced)


def database_preview_figure(
    db_dir: Path, *, parent_dir: Path | None = None, threshold: float | None = None
) -> Figure:
    """The figure of :func:`render_database_preview`."""
    from app.core.database import LocalizationDatabase
    from app.core.graph import graph_from_similarity

    database = LocalizationDatabase.open(Path(db_dir))
    base = LocalizationDatabase.open(Path(parent_dir)) if parent_dir is not None else database
    # The graph the reduction covered: tf-idf similarity, or the model's shared points.
    covisibility = _reduction_params(database).get("graph") == "covisibility"
    graph = base.covisibility_graph() if covisibility else base.similarity_graph()
    if threshold is None:
        threshold = _display_threshold(database, base, graph if covisibility else None)
    if threshold is not None:
        graph = graph_from_similarity(graph.adjacency, graph.ids, threshold=threshold)
    kept_names = set(database.image_names)
    keyframes = np.array([name in kept_names for name in graph.ids], dtype=bool)
    locations = dict(zip(base.image_names, base.locations, strict=True))
    model = base.model
    panels = 2 if model is not None and model.num_points > 0 else 1
    figure = Figure(figsize=(6.0 * panels, 5.6), dpi=100, layout="constrained")
    graph_axes = figure.add_subplot(1, panels, 1)
    edges = f", edges >= {threshold:.3g}" if threshold is not None else ""
    if covisibility:
        edges = f", >= {threshold:.0f} shared points" if threshold is not None else ""
    kept_label = "keyframes"
    if parent_dir is None:
        title = f"similarity graph: {len(graph.ids)} images{edges}"
    elif keyframes.all():
        # A point reduction keeps every image: they are not keyframes of anything.
        kept_label = "kept images"
        title = f"similarity graph: all {len(graph.ids)} images kept{edges}"
    else:
        title = f"keyframes: {int(keyframes.sum())} of {len(graph.ids)} images{edges}"
    draw_similarity_graph(
        graph_axes,
        graph.adjacency,
        keyframes if parent_dir is not None else None,
        title=title,
        groups=[locations[name] for name in graph.ids],
        keyframe_label=kept_label,
    )
    if panels == 2:
        place, in_place = _largest_place(model, locations)
        xyz_all, centres_all, _ = model_top_view_inputs(model)
        image_ids = list(model.images)
        shown = [
            k
            for k, image_id in enumerate(image_ids)
            if locations.get(model.images[image_id].name) == place
            and (parent_dir is None or model.images[image_id].name in kept_names)
        ]
        ups = [-_camera_rotation(model.images[image_ids[k]])[1] for k in shown]
        kept = input_points = None
        title = f"{place} from above\n{int(in_place.sum())} points" if place else None
        if parent_dir is not None:
            counts = top_view_points(base, database, place=place, in_place=in_place)
            kept, input_points, title = counts.kept, counts.input, counts.title()
        draw_point_cloud_top_view(
            figure.add_subplot(1, 2, 2),
            xyz_all[in_place],
            kept=kept,
            input_points=input_points,
            camera_centres=centres_all[shown],
            camera_up=np.mean(ups, axis=0) if ups else None,
            title=title,
            camera_label="keyframe cameras" if parent_dir is not None else "cameras",
        )
    return figure


def render_database_preview(
    db_dir: Path, out_png: Path, *, parent_dir: Path | None = None, threshold: float | None = None
) -> Path:
    """PNG preview of a database version: similarity graph with its images marked and each
    place named, and the top view of its point cloud (when it has a model) with axes in model
    units.

    With ``parent_dir`` (the database it was reduced from), the parent's graph is drawn with this
    version's images as the keyframes and the parent's points with this version's kept points,
    which is what a person wants to see of a reduction; the counts are those of
    :class:`TopViewPoints`. Graph edges are those at or above ``threshold`` (default: the
    reduction's own threshold, else the median similarity). With several places, the point
    cloud of the place with the most points is drawn. Raises :class:`InputError` when a folder
    is not a database.
    """
    return _save(
        database_preview_figure(db_dir, parent_dir=parent_dir, threshold=threshold), out_png
    )


def _camera_rotation(image) -> np.ndarray:
    from app.core.evaluation import qvec_to_rotation

    return qvec_to_rotation(image.qvec)


# --------------------------------------------------------------------------------------------
# Top view as data (drawn by clients, e.g. the web page with a localized camera on it)

#: Points of a top view sent to a client at most (a random sample above).
MAX_TOP_VIEW_POINTS = 4000


def place_top_view(
    database, place: str | None = None, *, max_points: int = MAX_TOP_VIEW_POINTS
) -> dict:
    """The top view of one place of an opened database with a model, as plain data.

    ``basis`` ``(2, 3)`` (:func:`top_view_basis` with the place's mean camera up) maps a world
    point ``X`` to the ground plane: ``(u, v) = basis @ X``, so a client can put any camera
    centre (e.g. a localized pose's ``center``) on the same axes. ``points`` are the ground-plane
    positions of (a sample of at most ``max_points`` of) the place's points, ``cameras`` those of
    its database images, ``bounds`` ``[[u_min, v_min], [u_max, v_max]]`` the 1st-99th percentile
    box of the points widened to hold the cameras. Units are those of the SfM model. ``place``
    None picks the place with the most points. InputError (field ``version`` without a model,
    ``place`` for a place without points).
    """
    from app.core.errors import InputError
    from app.core.evaluation import camera_center

    model = database.model
    if model is None or model.num_points == 0:
        raise InputError(
            "this version has no 3D points, so no top view (reduce a dataset with a model)",
            field="version",
        )
    locations = dict(zip(database.image_names, database.locations, strict=True))
    if place is None:
        place, in_place = _largest_place(model, locations)
    else:
        image_ids = [i for i, image in model.images.items() if locations.get(image.name) == place]
        in_place = np.zeros(model.num_points, dtype=bool)
        observed = np.isin(np.asarray(model.obs_image_id), image_ids)
        in_place[np.asarray(model.obs_point)[observed]] = True
        if not in_place.any():
            places = sorted(set(database.locations))
            raise InputError(
                f"place {place!r} has no 3D points in this version (places: {', '.join(places)})",
                field="place",
            )
    images = [image for image in model.images.values() if locations.get(image.name) == place]
    ups = [-_camera_rotation(image)[1] for image in images]
    xyz = np.asarray(model.xyz, dtype=np.float64)[in_place]
    basis = top_view_basis(np.mean(ups, axis=0) if ups else None, xyz)
    flat = xyz @ basis.T
    cameras = [basis @ camera_center(image.qvec, image.tvec) for image in images]
    low, high = np.percentile(flat, [1, 99], axis=0)
    for centre in cameras:
        low, high = np.minimum(low, centre), np.maximum(high, centre)
    shown = flat
    if len(flat) > max_points:
        shown = flat[np.random.default_rng(0).choice(len(flat), max_points, replace=False)]
    return {
        "place": place,
        "units": "SfM model units",
        "basis": basis.round(6).tolist(),
        "points_total": int(in_place.sum()),
        "points": np.round(shown, 3).tolist(),
        "cameras": [
            {"image": image.name, "position": np.round(centre, 3).tolist()}
            for image, centre in zip(images, cameras, strict=True)
        ],
        "bounds": [np.round(low, 3).tolist(), np.round(high, 3).tolist()],
    }
