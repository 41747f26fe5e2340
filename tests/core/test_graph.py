"""Similarity-graph input and primitives, checked against hand-made files and brute force."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from app.core.errors import InputError
from app.core.graph import (
    covisibility_graph,
    gather_neighbours,
    graph_from_similarity,
    read_graph,
    save_similarity_npz,
    uncoverable_vertices,
)


def _edges(graph) -> set[tuple[str, str]]:
    coo = sp.triu(graph.adjacency).tocoo()
    return {
        tuple(sorted((graph.ids[i], graph.ids[j]))) for i, j in zip(coo.row, coo.col, strict=True)
    }


def test_edge_list_ids_comments_loops_and_duplicates(tmp_path: Path) -> None:
    path = tmp_path / "g.txt"
    path.write_text(
        "# header comment\n"
        "img_b.jpg img_a.jpg 0.5   # trailing comment\n"
        "\n"
        "img_a.jpg img_b.jpg 0.9\n"  # duplicate (other orientation): larger weight kept
        "img_c.jpg img_c.jpg 1.0\n"  # self-loop
        "img_b.jpg img_c.jpg 0.2\n"
    )
    graph = read_graph(path)
    assert graph.ids == ("img_b.jpg", "img_a.jpg", "img_c.jpg")
    assert _edges(graph) == {("img_a.jpg", "img_b.jpg"), ("img_b.jpg", "img_c.jpg")}
    assert graph.self_loops_ignored == 1
    assert graph.duplicate_edges_ignored == 1
    assert graph.adjacency[0, 1] == pytest.approx(0.9)
    assert (graph.adjacency != graph.adjacency.T).nnz == 0
    assert graph.adjacency.diagonal().sum() == 0


def test_threshold_keeps_vertices_whose_edges_are_filtered(tmp_path: Path) -> None:
    path = tmp_path / "g.txt"
    path.write_text("a b 0.5\nb c 0.7\nc d 0.1\n")
    graph = read_graph(path, threshold=0.5)
    assert graph.ids == ("a", "b", "c", "d")
    assert _edges(graph) == {("a", "b"), ("b", "c")}


def test_unweighted_edge_list(tmp_path: Path) -> None:
    path = tmp_path / "g.txt"
    path.write_text("1 2\n2 3\n")
    graph = read_graph(path)
    assert graph.num_edges == 2 and graph.ids == ("1", "2", "3")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty"),
        ("# only a comment\n\n", "no edges"),
        ("a b 1\na b c d\n", "line 2"),
        ("a b 1\nb\n", "line 2"),
        ("a b x\n", "line 1: weight 'x' is not a number"),
        ("a b 0.5\nb c -1\n", "line 2: weight -1 is negative"),
        ("a b nan\n", "not a finite number"),
        ("a b 0\n", "every similarity is zero"),
    ],
)
def test_edge_list_errors_name_file_and_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(InputError) as error:
        read_graph(path)
    assert message in str(error.value)
    assert str(path) in str(error.value)


def test_threshold_errors(tmp_path: Path) -> None:
    path = tmp_path / "g.txt"
    path.write_text("a b 0.2\nb c 0.4\n")
    with pytest.raises(InputError, match="0.2 to 0.4") as error:
        read_graph(path, threshold=0.9)
    assert error.value.field == "threshold"
    unweighted = tmp_path / "u.txt"
    unweighted.write_text("a b 0.2\nb c\n")
    with pytest.raises(InputError, match="line 2 has no weight column"):
        read_graph(unweighted, threshold=0.1)


def test_unreadable_inputs(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="file not found"):
        read_graph(tmp_path / "missing.txt")
    with pytest.raises(InputError, match="not a regular file"):
        read_graph(tmp_path)
    binary = tmp_path / "image.jpg"
    binary.write_bytes(b"\xff\xd8\xff\xe0" + bytes(range(256)))
    with pytest.raises(InputError, match="not a UTF-8 edge list"):
        read_graph(binary)
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(InputError, match="not a scipy sparse .npz"):
        read_graph(broken)


def test_npz_with_and_without_ids(tmp_path: Path) -> None:
    similarity = np.array(
        [
            [1.0, 0.3, 0.0, 0.0],
            [0.3, 1.0, 0.8, 0.0],
            [0.0, 0.8, 1.0, 0.05],
            [0.0, 0.0, 0.05, 1.0],
        ]
    )
    named = tmp_path / "named.npz"
    save_similarity_npz(named, sp.csr_matrix(similarity), ["p", "q", "r", "s"])
    graph = read_graph(named, threshold=0.1)
    assert graph.ids == ("p", "q", "r", "s")
    assert _edges(graph) == {("p", "q"), ("q", "r")}
    assert graph.self_loops_ignored == 4
    plain = tmp_path / "plain.npz"
    sp.save_npz(plain, sp.csr_matrix(np.triu(similarity)))  # one triangle only: symmetrized
    graph = read_graph(plain)
    assert graph.ids == ("0", "1", "2", "3")
    assert _edges(graph) == {("0", "1"), ("1", "2"), ("2", "3")}
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind


def test_graph_from_similarity_validates() -> None:
    with pytest.raises(InputError, match="square"):
        graph_from_similarity(sp.csr_matrix(np.ones((2, 3))), ["a", "b"], threshold=None)
    with pytest.raises(InputError, match="2 ids"):
        graph_from_similarity(sp.csr_matrix(np.ones((3, 3))), ["a", "b"], threshold=None)
    with pytest.raises(InputError, match=">= 0"):
        graph_from_similarity(sp.csr_matrix(-np.ones((2, 2))), ["a", "b"], threshold=None)
    with pytest.raises(InputError, match="unique"):
        graph_from_similarity(sp.csr_matrix(np.ones((2, 2))), ["a", "a"], threshold=None)


def _peel_reference(dense: np.ndarray, k: int) -> np.ndarray:
    alive = np.ones(dense.shape[0], dtype=bool)
    changed = True
    while changed:
        degree = dense[:, alive].sum(axis=1)
        bad = alive & (degree < k)
        changed = bool(bad.any())
        alive &= ~bad
    return ~alive


@pytest.mark.parametrize("seed", range(20))
def test_uncoverable_vertices_is_the_k_core_complement(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 40))
    upper = np.triu(rng.random((n, n)) < rng.uniform(0.03, 0.3), 1)
    dense = (upper | upper.T).astype(np.int64)
    for k in (1, 2, 3):
        removed = uncoverable_vertices(sp.csr_matrix(dense.astype(float)), k)
        assert np.array_equal(removed, _peel_reference(dense, k))


def test_uncoverable_vertices_peels_a_path_completely() -> None:
    n = 50
    path = sp.diags([np.ones(n - 1), np.ones(n - 1)], [1, -1], format="csr")
    assert uncoverable_vertices(path, 2).all()
    assert not uncoverable_vertices(path, 1).any()


def test_gather_neighbours_matches_python_lists() -> None:
    rng = np.random.default_rng(3)
    upper = np.triu(rng.random((30, 30)) < 0.2, 1)
    matrix = sp.csr_matrix((upper | upper.T).astype(float))
    rows = np.array([5, 0, 5, 29, 7])
    owner, neighbours = gather_neighbours(matrix.indptr, matrix.indices, rows)
    for position, row in enumerate(rows):
        expected = matrix.indices[matrix.indptr[row] : matrix.indptr[row + 1]]
        assert np.array_equal(neighbours[owner == position], expected)


@pytest.mark.parametrize("min_shared", [1, 3])
def test_covisibility_graph_counts_shared_points(min_shared: int) -> None:
    rng = np.random.default_rng(7)
    tracks = [set(rng.choice(40, size=rng.integers(0, 15), replace=False)) for _ in range(9)]
    rows = [f for f, track in enumerate(tracks) for _ in track]
    cols = [p for track in tracks for p in track]
    # A repeated observation (one point seen twice in an image) still counts once.
    visibility = sp.coo_matrix(
        (np.ones(len(rows) + 1), (rows + rows[:1], cols + cols[:1])), shape=(9, 40)
    )
    graph = covisibility_graph(visibility, min_shared=min_shared).toarray()
    for f in range(9):
        for g in range(9):
            shared = len(tracks[f] & tracks[g])
            expected = shared if f != g and shared >= min_shared else 0
            assert graph[f, g] == expected, (f, g)


def test_default_threshold_is_the_quantile_of_the_edges_and_thresholding_keeps_the_rest():
    import numpy as np
    import scipy.sparse as sp

    from app.core.graph import (
        DEFAULT_THRESHOLD_QUANTILE,
        default_threshold,
        graph_from_similarity,
        threshold_graph,
    )

    rng = np.random.default_rng(4)
    dense = np.triu(rng.random((30, 30)) * (rng.random((30, 30)) < 0.4), k=1)
    graph = graph_from_similarity(
        sp.csr_matrix(dense + dense.T), [f"v{i}" for i in range(30)], threshold=None
    )
    weights = dense[dense > 0]
    expected = np.quantile(weights, DEFAULT_THRESHOLD_QUANTILE)
    assert default_threshold(graph) == pytest.approx(expected)
    strong = threshold_graph(graph, expected)
    kept = strong.adjacency.toarray()
    np.testing.assert_array_equal(kept > 0, (dense + dense.T) >= expected)
    assert strong.num_edges == int((weights >= expected).sum())
    # Above the largest weight no edge is left, and an edgeless graph's default threshold is 0.
    assert threshold_graph(graph, weights.max() + 1).num_edges == 0
    assert default_threshold(threshold_graph(graph, weights.max() + 1)) == 0.0
