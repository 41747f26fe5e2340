"""tf-idf, inverted file, similarity graph, vocabulary and matching against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.core.features import descriptors_unit
from app.core.retrieval import (
    InvertedFile,
    inverse_document_frequency,
    similarity_matrix,
    tfidf_vectors,
    word_counts,
)
from app.core.verify import match_in_cells, verify_homography
from app.core.vocabulary import Vocabulary, train_vocabulary


def _dense_tfidf(word_lists, vocab_size):
    """Direct dense computation: counts * log(N / N_w), rows L2-normalized."""
    counts = np.zeros((len(word_lists), vocab_size))
    for i, words in enumerate(word_lists):
        for w in words:
            counts[i, w] += 1
    documents = (counts > 0).sum(axis=0)
    idf = np.where(documents > 0, np.log(len(word_lists) / np.maximum(documents, 1)), 0.0)
    weighted = counts * idf
    norms = np.linalg.norm(weighted, axis=1, keepdims=True)
    return np.divide(weighted, norms, out=np.zeros_like(weighted), where=norms > 0), idf


word_lists_strategy = st.integers(2, 9).flatmap(
    lambda n: st.tuples(
        st.just(n),
        st.lists(st.lists(st.integers(0, 29), min_size=0, max_size=25), min_size=n, max_size=n),
        st.lists(st.integers(0, 29), min_size=1, max_size=25),
    )
)


@settings(max_examples=60, deadline=None)
@given(word_lists_strategy)
def test_tfidf_scores_equal_dense_computation(case):
    _, lists, query = case
    vocab = 30
    lists = [np.array(w, dtype=np.int64) for w in lists]
    dense, idf = _dense_tfidf(lists, vocab)
    counts = word_counts(lists, vocab)
    np.testing.assert_allclose(inverse_document_frequency(counts), idf)
    vectors = tfidf_vectors(counts, idf)
    np.testing.assert_allclose(vectors.toarray(), dense, atol=1e-12)
    # Query vector with the database's idf, scored through the posting lists.
    q_counts = np.bincount(query, minlength=vocab) * idf
    q_norm = np.linalg.norm(q_counts)
    q_dense = q_counts / q_norm if q_norm > 0 else q_counts
    scores = InvertedFile(vectors, idf).score(np.array(query))
    np.testing.assert_allclose(scores, dense @ q_dense, atol=1e-12)


@pytest.mark.parametrize("top_n", [1, 3, 100])
def test_similarity_matrix_is_top_n_of_dense_products(top_n):
    rng = np.random.default_rng(1)
    lists = [rng.integers(0, 40, rng.integers(5, 30)) for _ in range(23)]
    dense, idf = _dense_tfidf(lists, 40)
    full = dense @ dense.T
    np.fill_diagonal(full, 0)
    expected = np.zeros_like(full)
    for i in range(len(full)):
        best = np.argsort(-full[i], kind="stable")[:top_n]
        best = best[full[i, best] > 0.05]
        expected[i, best] = full[i, best]
    expected = np.maximum(expected, expected.T)
    got = similarity_matrix(
        tfidf_vectors(word_counts(lists, 40), idf), top_n=top_n, floor=0.05, block=5
    )
    assert got.diagonal().sum() == 0
    if top_n >= 22:
        np.testing.assert_allclose(got.toarray(), np.where(full > 0.05, full, 0), atol=1e-12)
    # Ties in the top-n may pick other columns; values and edge counts must agree.
    np.testing.assert_allclose(
        np.sort(got.toarray(), axis=1), np.sort(expected, axis=1), atol=1e-12
    )


def _unit(n, seed):
    x = np.abs(np.random.default_rng(seed).standard_normal((n, 128))).astype(np.float32)
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def test_vocabulary_assignment_is_the_tree_descent_and_round_trips(tmp_path):
    x = _unit(3000, 0)
    vocab = train_vocabulary(x, 200, seed=3)
    assert vocab.size == 200 and vocab.num_cells == 15
    assert vocab.cell_offsets[-1] == 200 and (np.diff(vocab.cell_offsets) >= 1).all()
    queries = _unit(500, 1)
    words, cells = vocab.assign(queries)
    # Brute force: nearest first-level centroid, then nearest word of that cell.
    d_cells = ((queries[:, None, :] - vocab.coarse[None]) ** 2).sum(-1)
    np.testing.assert_array_equal(cells, d_cells.argmin(1))
    word_cells = vocab.word_cells()
    d_words = ((queries[:, None, :] - vocab.words[None]) ** 2).sum(-1)
    d_words[word_cells[None, :] != cells[:, None]] = np.inf
    np.testing.assert_array_equal(words, d_words.argmin(1))
    path = tmp_path / "vocabulary.npz"
    vocab.save(path)
    loaded = Vocabulary.load(path)
    assert loaded.checksum == vocab.checksum
    np.testing.assert_array_equal(loaded.assign(queries)[0], words)
    # Deterministic for a seed.
    assert train_vocabulary(x, 200, seed=3).checksum == vocab.checksum


def test_match_in_cells_equals_brute_force_mutual_ratio_matching():
    rng = np.random.default_rng(2)
    train = _unit(300, 3)
    noise = rng.standard_normal((300, 128)).astype(np.float32) * 0.03
    query = descriptors_unit(np.abs(train + noise)[::-1].copy())
    q_cells = rng.integers(0, 4, len(query))
    t_cells = q_cells[::-1].copy()  # true partners share a cell
    t_cells[:40] = rng.integers(0, 4, 40)
    got = {tuple(p) for p in match_in_cells(query, q_cells, train, t_cells, ratio=0.8).tolist()}
    expected = set()
    for i in range(len(query)):
        cand = np.flatnonzero(t_cells == q_cells[i])
        d = np.linalg.norm(train[cand] - query[i], axis=1)
        order = np.argsort(d)
        j = cand[order[0]]
        if len(cand) > 1 and not d[order[0]] < 0.8 * d[order[1]]:
            continue
        back = np.flatnonzero(q_cells == t_cells[j])
        if back[np.argmin(np.linalg.norm(query[back] - train[j], axis=1))] != i:
            continue
        expected.add((i, int(j)))
    assert got == expected
    assert len(got) > 200  # most true partners (260 share a cell) survive


def test_homography_verification_finds_the_planted_inliers():
    rng = np.random.default_rng(4)
    H = np.array([[1.1, 0.05, 20], [-0.03, 0.95, -10], [1e-4, -5e-5, 1.0]])
    src = rng.uniform(0, 1000, (300, 2))
    dst_h = np.column_stack([src, np.ones(300)]) @ H.T
    dst = dst_h[:, :2] / dst_h[:, 2:]
    dst[200:] = rng.uniform(0, 1000, (100, 2))  # outliers
    dst[:200] += rng.normal(0, 0.5, (200, 2))
    pairs = np.column_stack([np.arange(300), np.arange(300)])
    check = verify_homography(src, dst, pairs, ransac_px=4.0)
    assert check.matches == 300
    assert 195 <= check.inliers <= 203
    assert check.inlier_ratio == pytest.approx(check.inliers / 300)
    assert verify_homography(src, dst, pairs[:50], min_matches=100).inliers == 0
