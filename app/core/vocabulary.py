"""Visual vocabulary: a two-level hierarchical k-means (a vocabulary tree of depth 2) with faiss.

Havlena et al. Sec. 2.3 quantize features with a 200,000-word vocabulary. A flat k-means of that
size is out of reach on a small machine (training cost n x K x d per iteration), and so is a flat
nearest-word search per query feature. The tree (Nister & Stewenius 2006) makes both cheap: the
first level has ``ceil(sqrt(K))`` cells trained on the sample; each cell's descriptors are then
clustered into a number of words proportional to the cell's share of the sample, for K words in
all. A descriptor's word is the nearest word of its nearest cell (exact within the cell). The
first-level cell also serves as the candidate filter for approximate descriptor matching
(:mod:`app.core.verify`, :mod:`app.core.pose`).

Descriptors are RootSIFT float32 unit vectors (:func:`app.core.features.descriptors_unit`).
"""

from __future__ import annotations

import hashlib
import math
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import faiss
import numpy as np
from threadpoolctl import ThreadpoolController

from app.core.errors import InputError

VOCABULARY_FORMAT = "slimloc-vocabulary"


_threadpools: ThreadpoolController | None = None
_single = threading.local()


@contextmanager
def single_threaded() -> Iterator[None]:
    """Run faiss (OpenMP) and BLAS on one thread (re-entrant; cheap when nested).

    Measured on the 2-core CI machine under load: k-means of 200k descriptors took 120 s wall
    with faiss's default two OpenMP threads and 22 s with one (busy-waiting threads fight over
    the cores); tiny per-cell products are likewise slower with BLAS threads. Workers scale by
    processes instead.
    """
    global _threadpools
    if getattr(_single, "depth", 0):
        _single.depth += 1
        try:
            yield
        finally:
            _single.depth -= 1
        return
    if _threadpools is None:
        # Introspecting the loaded libraries costs ~2 ms: do it once (after numpy/faiss load).
        _threadpools = ThreadpoolController()
    previous = faiss.omp_get_max_threads()
    faiss.omp_set_num_threads(1)
    _single.depth = 1
    try:
        with _threadpools.limit(limits=1):
            yield
    finally:
        _single.depth = 0
        faiss.omp_set_num_threads(previous)


@dataclass(frozen=True)
class Vocabulary:
    """``coarse`` (C, 128) float32 first-level centroids; ``words`` (K, 128) float32 leaves,
    grouped by cell: the words of cell c are ``words[cell_offsets[c]:cell_offsets[c + 1]]``."""

    coarse: np.ndarray
    words: np.ndarray
    cell_offsets: np.ndarray

    @property
    def size(self) -> int:
        return int(self.words.shape[0])

    @property
    def num_cells(self) -> int:
        return int(self.coarse.shape[0])

    @property
    def checksum(self) -> str:
        """sha256 of the stored arrays: identifies the vocabulary a database was built with."""
        digest = hashlib.sha256()
        for array in (self.coarse, self.words, self.cell_offsets):
            digest.update(np.ascontiguousarray(array).tobytes())
        return digest.hexdigest()

    def word_cells(self) -> np.ndarray:
        """(K,) int32 first-level cell of every word."""
        return np.repeat(np.arange(self.num_cells, dtype=np.int32), np.diff(self.cell_offsets))

    def assign_cells(self, descriptors: np.ndarray) -> np.ndarray:
        """(N,) int32 nearest first-level cell of each (N, 128) float32 unit descriptor."""
        if len(descriptors) == 0:
            return np.zeros(0, np.int32)
        index = faiss.IndexFlatL2(self.coarse.shape[1])
        index.add(self.coarse)
        with single_threaded():
            _, nearest = index.search(np.ascontiguousarray(descriptors, dtype=np.float32), 1)
        return nearest[:, 0].astype(np.int32)

    def assign(self, descriptors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Words and cells ((N,) int32 each) of (N, 128) float32 unit descriptors."""
        x = np.ascontiguousarray(descriptors, dtype=np.float32)
        with single_threaded():
            cells = self.assign_cells(x)
            words = np.zeros(len(x), np.int32)
            order = np.argsort(cells, kind="stable")
            bounds = np.searchsorted(cells[order], np.arange(self.num_cells + 1))
            self._assign_in_cells(x, order, bounds, words)
        return words, cells

    def _assign_in_cells(
        self, x: np.ndarray, order: np.ndarray, bounds: np.ndarray, words: np.ndarray
    ) -> None:
        for cell in np.flatnonzero(np.diff(bounds)):
            rows = order[bounds[cell] : bounds[cell + 1]]
            lo, hi = self.cell_offsets[cell], self.cell_offsets[cell + 1]
            leaves = self.words[lo:hi]
            # argmin |x - w|^2 = argmax 2 x.w - |w|^2
            score = 2.0 * (x[rows] @ leaves.T) - (leaves * leaves).sum(axis=1)
            words[rows] = lo + np.argmax(score, axis=1)

    def save(self, path: Path) -> None:
        # float16 halves the file; the checksum is taken on what is stored, so it is exact.
        np.savez(
            path,
            format=np.array(VOCABULARY_FORMAT),
            coarse=self.coarse.astype(np.float16),
            words=self.words.astype(np.float16),
            cell_offsets=self.cell_offsets.astype(np.int64),
        )

    @classmethod
    def load(cls, path: Path) -> Vocabulary:
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data["format"]) != VOCABULARY_FORMAT:
                    raise KeyError("format")
                return cls._from_stored(data["coarse"], data["words"], data["cell_offsets"])
        except (OSError, KeyError, ValueError) as error:
            raise InputError(
                f"{path} is not a slimloc vocabulary (.npz written by `slimloc index`)",
                field="vocabulary",
            ) from error

    @classmethod
    def _from_stored(cls, coarse: np.ndarray, words: np.ndarray, offsets: np.ndarray) -> Vocabulary:
        # Round through float16 so a freshly trained vocabulary equals its reloaded copy.
        return cls(
            coarse.astype(np.float16).astype(np.float32),
            words.astype(np.float16).astype(np.float32),
            offsets.astype(np.int64),
        )


def _kmeans(x: np.ndarray, k: int, *, seed: int, niter: int) -> np.ndarray:
    if k >= len(x):
        return x.copy()
    kmeans = faiss.Kmeans(
        x.shape[1],
        k,
        niter=niter,
        seed=seed,
        verbose=False,
        min_points_per_centroid=1,
        max_points_per_centroid=1 << 30,
    )
    kmeans.train(x)
    return np.asarray(kmeans.centroids, dtype=np.float32)


def train_vocabulary(
    descriptors: np.ndarray,
    size: int,
    *,
    seed: int = 0,
    max_samples: int = 200_000,
    niter: int = 10,
    should_stop=None,
) -> Vocabulary:
    """Train a K-word two-level vocabulary on (N, 128) float32 unit descriptors.

    At most ``max_samples`` descriptors are used (drawn uniformly with ``seed``); K is capped at
    the sample size. Deterministic for a given seed and input.
    """
    with single_threaded():
        return _train(
            descriptors,
            size,
            seed=seed,
            max_samples=max_samples,
            niter=niter,
            should_stop=should_stop,
        )


def _train(descriptors, size, *, seed, max_samples, niter, should_stop) -> Vocabulary:
    x = np.ascontiguousarray(descriptors, dtype=np.float32)
    if len(x) == 0:
        raise InputError("no features to train a vocabulary on", field="images")
    rng = np.random.default_rng(seed)
    if len(x) > max_samples:
        x = x[np.sort(rng.choice(len(x), max_samples, replace=False))]
    size = max(1, min(int(size), len(x)))
    num_cells = max(1, min(math.ceil(math.sqrt(size)), len(x)))
    coarse = _kmeans(x, num_cells, seed=seed, niter=niter)
    num_cells = len(coarse)
    index = faiss.IndexFlatL2(x.shape[1])
    index.add(coarse)
    _, nearest = index.search(x, 1)
    cells = nearest[:, 0]
    counts = np.bincount(cells, minlength=num_cells)
    # Words per cell proportional to its share of the sample (largest remainder), >= 1, <= count.
    share = counts / counts.sum() * size
    per_cell = np.minimum(np.maximum(np.floor(share).astype(np.int64), 1), np.maximum(counts, 1))
    remainder = size - per_cell.sum()
    for cell in np.argsort(-(share - np.floor(share))):
        if remainder <= 0:
            break
        if per_cell[cell] < counts[cell]:
            per_cell[cell] += 1
            remainder -= 1
    leaves = []
    for cell in range(num_cells):
        if should_stop is not None and should_stop():
            raise InterruptedError("vocabulary training cancelled")
        members = x[cells == cell]
        if len(members) == 0:
            leaves.append(coarse[cell : cell + 1])
            continue
        leaves.append(_kmeans(members, int(per_cell[cell]), seed=seed + cell + 1, niter=niter))
    offsets = np.concatenate([[0], np.cumsum([len(w) for w in leaves])]).astype(np.int64)
    return Vocabulary._from_stored(coarse, np.concatenate(leaves), offsets)
