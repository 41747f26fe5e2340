"""Image-similarity graphs: reading, thresholding, pre-processing and components.

The graph ``G`` of Sec. 2 of Havlena et al. has one vertex per image and an edge between two
co-located images; Sec. 2.3 obtains it by thresholding an image-similarity matrix. This module
builds that graph from an edge-list text file, a scipy sparse similarity matrix (``.npz``) or an
in-memory matrix, and provides the vectorized graph primitives the keyframe selection needs
(recursive removal of uncoverable vertices, connected components, neighbourhood gathers).

Conventions: a similarity of 0 means "unrelated" (as in a sparse matrix), so zero-weight entries
are never edges; negative or non-finite similarities are rejected; when a pair is given twice
(both orientations of a symmetric matrix count once) the larger similarity is kept.
"""

from __future__ import annotations

import math
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components as _csgraph_components

from app.core.atomic import atomic_file
from app.core.errors import InputError

_NPZ_MAGIC = b"PK\x03\x04"


@dataclass(frozen=True)
class SimilarityGraph:
    """An undirected image graph.

    ``adjacency`` is an ``(n, n)`` symmetric CSR matrix with sorted indices, float64 weights > 0
    (the similarity of each edge) and an empty diagonal; row ``i`` is the vertex ``ids[i]``.
    ``self_loops_ignored`` / ``duplicate_edges_ignored`` count input entries that were dropped.
    """

    ids: tuple[str, ...]
    adjacency: sp.csr_matrix
    self_loops_ignored: int = 0
    duplicate_edges_ignored: int = 0

    @property
    def num_vertices(self) -> int:
        return len(self.ids)

    @property
    def num_edges(self) -> int:
        return int(self.adjacency.nnz // 2)


def read_graph(path: Path, *, threshold: float | None = None) -> SimilarityGraph:
    """Read an edge list (``a b`` or ``a b weight`` per line, ``#`` comments) or a ``.npz``.

    A ``.npz`` is a scipy sparse similarity matrix (``scipy.sparse.save_npz``), optionally with
    an ``ids`` array (see :func:`save_similarity_npz`). Edges are the entries with similarity
    ``>= threshold`` (every listed edge / stored non-zero when ``threshold`` is None). Raises
    :class:`InputError` naming the file (and line) for anything unreadable or malformed.
    """
    path = Path(path)
    field = str(path)
    if not path.exists():
        raise InputError("file not found", field=field)
    if not path.is_file():
        raise InputError("not a regular file (expected an edge list or a .npz)", field=field)
    try:
        with path.open("rb") as handle:
            head = handle.read(4)
    except OSError as error:
        raise InputError(f"cannot read file: {error.strerror}", field=field) from error
    if not head:
        raise InputError("file is empty (expected an edge list or a .npz)", field=field)
    if head == _NPZ_MAGIC or path.suffix.lower() == ".npz":
        return _read_npz(path, threshold)
    return _read_edge_list(path, threshold)


def graph_from_similarity(
    similarity: sp.spmatrix | np.ndarray,
    ids: Sequence[str],
    *,
    threshold: float | None,
    source: str = "similarity",
) -> SimilarityGraph:
    """The graph of a square similarity matrix: an edge where ``similarity >= threshold``.

    ``similarity`` is ``(n, n)``; the diagonal is ignored (counted in ``self_loops_ignored``),
    asymmetric entries are symmetrized with the larger value, and with ``threshold=None`` every
    stored non-zero is an edge (Sec. 2.3 of Havlena et al.).
    """
    matrix = sp.coo_matrix(similarity)
    if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
        raise InputError(
            f"similarity matrix must be square, got shape {matrix.shape}", field=source
        )
    ids = tuple(str(name) for name in ids)
    if len(ids) != matrix.shape[0]:
        raise InputError(
            f"{len(ids)} ids for a {matrix.shape[0]}x{matrix.shape[0]} similarity matrix",
            field=source,
        )
    if len(set(ids)) != len(ids):
        raise InputError("vertex ids must be unique", field=source)
    weights = np.asarray(matrix.data, dtype=np.float64)
    if weights.size and not np.all(np.isfinite(weights)):
        raise InputError("similarities must be finite numbers (found NaN or inf)", field=source)
    if weights.size and weights.min() < 0:
        raise InputError(f"similarities must be >= 0 (found {weights.min():g})", field=source)
    return _build_graph(
        ids,
        np.asarray(matrix.row, dtype=np.int64),
        np.asarray(matrix.col, dtype=np.int64),
        weights,
        threshold=threshold,
        source=source,
        duplicates_are_symmetric=True,
    )


def save_similarity_npz(path: Path, similarity: sp.spmatrix, ids: Sequence[str]) -> None:
    """Write ``similarity`` in ``scipy.sparse.save_npz``'s CSR format plus an ``ids`` array.

    The file is written to a temporary name in the same folder and renamed into place, so a
    reader never sees half a file.
    """
    path = Path(path)
    matrix = sp.csr_matrix(similarity)
    ids_array = np.asarray([str(name) for name in ids], dtype=str)
    if ids_array.shape[0] != matrix.shape[0]:
        raise InputError(
            f"{ids_array.shape[0]} ids for a matrix with {matrix.shape[0]} rows", field="ids"
        )
    with atomic_file(path, suffix=".npz") as stream:
        np.savez_compressed(
            stream,
            format=np.array("csr"),
            shape=np.array(matrix.shape),
            data=matrix.data,
            indices=matrix.indices,
            indptr=matrix.indptr,
            ids=ids_array,
        )


def _read_npz(path: Path, threshold: float | None) -> SimilarityGraph:
    field = str(path)
    try:
        with np.load(path, allow_pickle=False) as archive:
            names = set(archive.files)
            ids_array = archive["ids"] if "ids" in names else None
        matrix = sp.load_npz(path)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as error:
        raise InputError(
            f"not a scipy sparse .npz similarity matrix ({error})", field=field
        ) from error
    n = matrix.shape[0]
    if ids_array is None:
        ids: Sequence[str] = [str(i) for i in range(n)]
    else:
        if ids_array.ndim != 1 or ids_array.dtype.kind not in "US":
            raise InputError("the 'ids' array must be a 1-D array of strings", field=field)
        ids = [str(name) for name in ids_array.tolist()]
    return graph_from_similarity(matrix, ids, threshold=threshold, source=field)


def _read_edge_list(path: Path, threshold: float | None) -> SimilarityGraph:
    field = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as error:
        raise InputError(
            f"not a UTF-8 edge list (byte {error.start} is not text); expected lines "
            "'a b' or 'a b weight', or a .npz similarity matrix",
            field=field,
        ) from error
    except OSError as error:
        raise InputError(f"cannot read file: {error.strerror}", field=field) from error

    index: dict[str, int] = {}
    rows: list[int] = []
    cols: list[int] = []
    weights: list[float] = []
    unweighted_line = 0
    for line_number, line in enumerate(text.splitlines(), start=1):
        tokens = line.split()
        for position, token in enumerate(tokens):
            if token.startswith("#"):
                tokens = tokens[:position]
                break
        if not tokens:
            continue
        if len(tokens) not in (2, 3):
            raise InputError(
                f"line {line_number}: expected 'a b' or 'a b weight', got {len(tokens)} fields",
                field=field,
            )
        if len(tokens) == 3:
            try:
                weight = float(tokens[2])
            except ValueError:
                raise InputError(
                    f"line {line_number}: weight {tokens[2]!r} is not a number", field=field
                ) from None
            if not math.isfinite(weight):
                raise InputError(
                    f"line {line_number}: weight {tokens[2]!r} is not a finite number",
                    field=field,
                )
            if weight < 0:
                raise InputError(
                    f"line {line_number}: weight {tokens[2]} is negative; similarities must "
                    "be >= 0",
                    field=field,
                )
        else:
            weight = 1.0
            unweighted_line = unweighted_line or line_number
        rows.append(index.setdefault(tokens[0], len(index)))
        cols.append(index.setdefault(tokens[1], len(index)))
        weights.append(weight)
    if not rows:
        raise InputError("no edges (only blank or comment lines)", field=field)
    if threshold is not None and unweighted_line:
        raise InputError(
            f"line {unweighted_line} has no weight column, but a threshold needs one "
            "(write 'a b weight', or drop --threshold)",
            field=field,
        )
    return _build_graph(
        tuple(index),
        np.asarray(rows, dtype=np.int64),
        np.asarray(cols, dtype=np.int64),
        np.asarray(weights, dtype=np.float64),
        threshold=threshold,
        source=field,
        duplicates_are_symmetric=False,
    )


def _build_graph(
    ids: tuple[str, ...],
    rows: np.ndarray,
    cols: np.ndarray,
    weights: np.ndarray,
    *,
    threshold: float | None,
    source: str,
    duplicates_are_symmetric: bool,
) -> SimilarityGraph:
    """Symmetric CSR adjacency from entry lists ``rows``/``cols``/``weights`` (each ``(m,)``).

    For a matrix, ``(i, j)`` and ``(j, i)`` are one pair stored twice (not a duplicate); only
    repeated ``(i, j)`` entries count as duplicates. For an edge list every repeated unordered
    pair is a duplicate line.
    """
    n = len(ids)
    if threshold is not None and not math.isfinite(threshold):
        raise InputError(f"threshold must be a finite number, got {threshold}", field="threshold")
    loops = rows == cols
    self_loops = int(np.count_nonzero(loops))
    rows, cols, weights = rows[~loops], cols[~loops], weights[~loops]
    low = np.minimum(rows, cols)
    high = np.maximum(rows, cols)
    if duplicates_are_symmetric:
        entry_keys = rows * n + cols
        duplicates = int(entry_keys.size - np.unique(entry_keys).size)
    pair_keys = low * n + high
    order = np.lexsort((-weights, pair_keys))  # per pair, the largest similarity first
    pair_keys, weights = pair_keys[order], weights[order]
    first = np.ones(pair_keys.size, dtype=bool)
    first[1:] = pair_keys[1:] != pair_keys[:-1]
    if not duplicates_are_symmetric:
        duplicates = int(pair_keys.size - np.count_nonzero(first))
    pair_keys, weights = pair_keys[first], weights[first]

    positive = weights > 0
    if not np.any(positive):
        raise InputError("no edges: every similarity is zero", field=source)
    if threshold is not None:
        keep = positive & (weights >= threshold)
        if not np.any(keep):
            observed = weights[positive]
            raise InputError(
                f"{threshold:g} leaves no edges; the similarities in {source} range from "
                f"{observed.min():g} to {observed.max():g}",
                field="threshold",
            )
    else:
        keep = positive
    pair_keys, weights = pair_keys[keep], weights[keep]
    low, high = pair_keys // n, pair_keys % n
    adjacency = sp.csr_matrix(
        (
            np.concatenate([weights, weights]),
            (np.concatenate([low, high]), np.concatenate([high, low])),
        ),
        shape=(n, n),
    )
    adjacency.sort_indices()
    return SimilarityGraph(
        ids=ids,
        adjacency=adjacency,
        self_loops_ignored=self_loops,
        duplicate_edges_ignored=duplicates,
    )


# --- vectorized graph primitives on CSR structure (indptr, indices) -------------------------


def gather_neighbours(
    indptr: np.ndarray, indices: np.ndarray, rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Concatenated neighbour lists of ``rows`` (shape ``(r,)``) without a Python loop.

    Returns ``(owner, neighbour)``, both ``(sum of degrees,)``: ``owner[t]`` is the position in
    ``rows`` whose list ``neighbour[t]`` belongs to, in CSR order.
    """
    rows = np.asarray(rows, dtype=np.int64)
    starts = indptr[rows].astype(np.int64)
    lengths = indptr[rows + 1].astype(np.int64) - starts
    total = int(lengths.sum())
    owner = np.repeat(np.arange(rows.size, dtype=np.int64), lengths)
    offsets = np.cumsum(lengths) - lengths
    positions = np.arange(total, dtype=np.int64) - np.repeat(offsets - starts, lengths)
    return owner, indices[positions].astype(np.int64)


def uncoverable_vertices(adjacency: sp.csr_matrix, cover_number: int) -> np.ndarray:
    """Vertices removed by the pre-processing of Sec. 2.3 of Havlena et al.

    A vertex with fewer than ``cover_number`` neighbours can never be covered (nor selected,
    since selected vertices must be covered too), so it is removed, which may leave its
    neighbours uncoverable in turn: the survivors are the ``cover_number``-core of the graph.
    Returns a bool mask ``(n,)`` of removed vertices. Peeling proceeds frontier by frontier, so
    each round costs the degrees of the vertices just removed, not ``O(n)``.
    """
    indptr, indices = adjacency.indptr, adjacency.indices
    degree = np.diff(indptr).astype(np.int64)
    removed = degree < cover_number
    frontier = np.flatnonzero(removed)
    while frontier.size:
        _, touched = gather_neighbours(indptr, indices, frontier)
        touched = touched[~removed[touched]]
        np.subtract.at(degree, touched, 1)
        candidates = np.unique(touched)
        frontier = candidates[degree[candidates] < cover_number]
        removed[frontier] = True
    return removed


def connected_components(adjacency: sp.csr_matrix) -> tuple[int, np.ndarray]:
    """``(count, labels (n,))`` of the undirected graph, labels numbered by smallest vertex."""
    if adjacency.shape[0] == 0:
        return 0, np.zeros(0, dtype=np.int64)
    count, labels = _csgraph_components(adjacency, directed=False)
    # csgraph already numbers components in order of their smallest vertex; keep it explicit.
    return int(count), labels.astype(np.int64)


def induced_subgraph(adjacency: sp.csr_matrix, vertices: np.ndarray) -> sp.csr_matrix:
    """The subgraph induced by ``vertices`` (``(s,)`` indices), rows in that order."""
    vertices = np.asarray(vertices, dtype=np.int64)
    sub = adjacency[vertices][:, vertices]
    return sp.csr_matrix(sub)


def covisibility_graph(visibility: sp.spmatrix, *, min_shared: int = 1) -> sp.csr_matrix:
    """Images x images graph of shared 3D points: ``(F, F)`` symmetric CSR, float64 weights.

    ``visibility`` is the ``(F, P)`` images x points incidence of an SfM model. The weight of
    edge (f, g) is the number of points both images observe; an edge exists when that number
    is >= ``min_shared``; the diagonal is empty. Havlena et al. (Sec. 2.3) define an edge as
    two images that "share a significant part of the view-field", ideally found "by matching
    all image pairs and verifying pairwise geometries", and use tf-idf similarity as a cheaper
    proxy; an SfM model has already verified those geometries, and its points' tracks give the
    exact answer at the cost of one sparse product.
    """
    incidence = sp.csr_matrix(visibility, dtype=np.float32)
    incidence.sum_duplicates()
    incidence.data[:] = 1.0
    shared = (incidence @ incidence.T).tocoo()
    keep = (shared.row != shared.col) & (shared.data >= min_shared)
    graph = sp.csr_matrix(
        (shared.data[keep].astype(np.float64), (shared.row[keep], shared.col[keep])),
        shape=shared.shape,
    )
    graph.sort_indices()
    return graph


# Without a threshold, a keyframe reduction of a database keeps only the edges at or above this
# quantile of the graph's within-place edge weights (docs/keyframes.md, "Default threshold").
DEFAULT_THRESHOLD_QUANTILE = 0.7


def default_threshold(
    graph: SimilarityGraph, quantile: float = DEFAULT_THRESHOLD_QUANTILE
) -> float:
    """The ``quantile`` of the graph's edge weights (each undirected edge once); 0 without edges.

    A stored similarity graph keeps every image's 50 most similar images, so nearly every pair
    of a place is an edge and its dominating set is a handful of images that are "similar" to
    everything only in the weak sense of sharing common words: on a 100-photo statue those 2
    keyframes recognized 0 of 35 held-out photos. A keyframe must stand in for its neighbours
    when a query is verified, which takes the strong edges; a quantile adapts to the vocabulary
    size and to each database's own distribution (Havlena et al. used 0.075-0.15 with 200k
    words; our 10k-word sets have a median edge of about 0.11 and a 90 % quantile of 0.34).
    0.7 is the lowest quantile that kept >= 95 % of the recognitions on the tourist sets'
    leave-one-out benchmark (docs/keyframes.md, "Default threshold").
    """
    values = sp.triu(graph.adjacency, k=1).data
    return float(np.quantile(values, quantile)) if len(values) else 0.0


def threshold_graph(graph: SimilarityGraph, threshold: float) -> SimilarityGraph:
    """``graph`` with only its edges of weight ``>= threshold``."""
    adjacency = graph.adjacency.copy()
    adjacency.data[adjacency.data < threshold] = 0.0
    adjacency.eliminate_zeros()
    adjacency.sort_indices()
    return SimilarityGraph(
        ids=graph.ids,
        adjacency=sp.csr_matrix(adjacency),
        self_loops_ignored=graph.self_loops_ignored,
        duplicate_edges_ignored=graph.duplicate_edges_ignored,
    )
