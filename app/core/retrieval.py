"""tf-idf image vectors, the inverted file and the image-similarity graph (Havlena et al. Sec. 2.3).

An image is the bag of its features' visual words. Its tf-idf vector (Sivic & Zisserman 2003)
has entry ``n_iw * idf_w`` for word w, with ``n_iw`` the count of word w in image i and
``idf_w = log(N / N_w)`` (N database images, N_w of them containing w), L2-normalized. The
similarity of two images is the dot product of their vectors (Havlena et al. Sec. 2.3 and 3.2).
The database's (N, K) tf-idf matrix is kept in CSC form: its columns are the posting lists of an
inverted file, and scoring a query is one sparse product.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp


def word_counts(word_lists: Sequence[np.ndarray], vocab_size: int) -> sp.csr_matrix:
    """(N, K) float64 counts of each word per image from N arrays of word ids."""
    lengths = np.array([len(w) for w in word_lists], dtype=np.int64)
    rows = np.repeat(np.arange(len(word_lists)), lengths)
    cols = (
        np.concatenate([np.asarray(w, dtype=np.int64) for w in word_lists])
        if len(word_lists)
        else np.zeros(0, np.int64)
    )
    counts = sp.csr_matrix(
        (np.ones(len(cols)), (rows, cols)), shape=(len(word_lists), vocab_size), dtype=np.float64
    )
    counts.sum_duplicates()
    return counts


def inverse_document_frequency(counts: sp.csr_matrix) -> np.ndarray:
    """(K,) idf_w = log(N / N_w); 0 for words no database image contains."""
    n_images = counts.shape[0]
    documents = np.bincount(counts.indices, minlength=counts.shape[1]).astype(np.float64)
    idf = np.zeros(counts.shape[1])
    seen = documents > 0
    idf[seen] = np.log(n_images / documents[seen])
    return idf


def tfidf_vectors(counts: sp.csr_matrix, idf: np.ndarray) -> sp.csr_matrix:
    """(N, K) L2-normalized tf-idf rows; a row with no weight (no features) stays zero."""
    weighted = sp.csr_matrix(counts.multiply(idf[np.newaxis, :]), dtype=np.float64)
    weighted.eliminate_zeros()
    norms = np.sqrt(np.asarray(weighted.multiply(weighted).sum(axis=1)).ravel())
    scale = np.divide(1.0, norms, out=np.zeros_like(norms), where=norms > 0)
    return sp.csr_matrix(sp.diags(scale) @ weighted)


class InvertedFile:
    """Posting lists of the database tf-idf matrix; ``score`` = dot products with all images."""

    def __init__(self, tfidf: sp.spmatrix, idf: np.ndarray):
        self.postings = sp.csc_matrix(tfidf)
        self.idf = np.asarray(idf, dtype=np.float64)

    @property
    def num_images(self) -> int:
        return int(self.postings.shape[0])

    def query_vector(self, words: np.ndarray) -> sp.csr_matrix:
        """(1, K) tf-idf vector of a query from its (M,) word ids, with the database's idf."""
        return tfidf_vectors(word_counts([words], len(self.idf)), self.idf)

    def score(self, words: np.ndarray) -> np.ndarray:
        """(N,) similarity of the query to each database image (Havlena et al. Sec. 3.2)."""
        query = sp.csr_matrix(self.query_vector(words))
        # Only the posting lists of the query's words are touched.
        return np.asarray(self.postings[:, query.indices] @ query.data).ravel()


def similarity_matrix(
    tfidf: sp.spmatrix, *, top_n: int = 50, floor: float = 0.0, block: int = 256
) -> sp.csr_matrix:
    """Sparse symmetric (N, N) image similarities, empty diagonal (Havlena et al. Sec. 2.3).

    For each image, its ``top_n`` most similar other images with similarity > ``floor`` are kept
    (computed ``block`` rows at a time, so memory stays O(block x N) and the dense N x N matrix is
    never formed); the result is symmetrized with the maximum, so an edge kept by either end is
    kept with its exact value.
    """
    matrix = sp.csr_matrix(tfidf)
    n = matrix.shape[0]
    transpose = sp.csr_matrix(matrix.T)
    rows, cols, vals = [], [], []
    for start in range(0, n, block):
        stop = min(n, start + block)
        scores = (matrix[start:stop] @ transpose).toarray()
        scores[np.arange(stop - start), np.arange(start, stop)] = 0.0
        k = min(top_n, n - 1)
        if k <= 0:
            continue
        best = np.argpartition(-scores, k - 1, axis=1)[:, :k]
        best_vals = np.take_along_axis(scores, best, axis=1)
        keep = best_vals > floor
        r = np.repeat(np.arange(start, stop), k).reshape(-1, k)
        rows.append(r[keep])
        cols.append(best[keep])
        vals.append(best_vals[keep])
    if rows:
        rows_a, cols_a, vals_a = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    else:
        rows_a = cols_a = np.zeros(0, np.int64)
        vals_a = np.zeros(0)
    upper = sp.csr_matrix((vals_a, (rows_a, cols_a)), shape=(n, n))
    upper.sum_duplicates()
    return sp.csr_matrix(upper.maximum(upper.T))


def similarity_quantiles(similarity: sp.spmatrix) -> dict[str, float]:
    """Quantiles of the stored (upper-triangle) similarities, to help choose ``--threshold``."""
    values = sp.triu(similarity, k=1).data
    if len(values) == 0:
        return {}
    qs = (0.5, 0.75, 0.9, 0.95, 0.99)
    return {f"q{int(q * 100)}": float(np.quantile(values, q)) for q in qs}
