"""Localizing a photo against a database: place recognition, then 6-DoF pose.

1. Features: SIFT as for the database (same max side, feature cap and pixel limit).
2. Retrieval: tf-idf scores against every database image (Havlena et al. Sec. 3.2), top ``top_k``.
3. Verification: descriptor matching and homography RANSAC (``ransac_px`` in working-resolution
   pixels) per candidate; candidates with at least ``min_inliers`` inliers and an inlier ratio
   above ``min_inlier_ratio`` qualify, the one with the highest inlier ratio is the match and its
   place the answer (Havlena et al. Sec. 3.2).
4. Pose (databases with 3D points only): 2D-3D matches (Park et al. Sec. 3.2, Eq. (6)) against the
   points seen by the matched image and its ``pose_neighbours`` most similar images of the same
   place (with no verified match: by the top retrieved images, and then the place of the pose's
   image is the answer), pycolmap absolute pose, registered with at least ``min_pose_inliers``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.core.database import LocalizationDatabase
from app.core.errors import InputError
from app.core.features import ImageFeatures, descriptors_unit, image_features
from app.core.pose import estimate_pose, match_2d_3d
from app.core.retrieval import InvertedFile
from app.core.verify import match_in_cells, verify_homography
from app.core.vocabulary import single_threaded


@dataclass(frozen=True)
class LocalizeConfig:
    """Thresholds of place recognition and pose; defaults from Havlena et al. and Park et al.

    ``ratio``: Lowe's ratio for image-image matches; ``pose_matching``: "mahalanobis" (Park et al.
    Eq. (6), threshold ``mahalanobis_threshold`` with covariance C + ``variance_prior`` I) or
    "ratio" (``pose_ratio``); ``pose_ransac_px``: absolute-pose RANSAC threshold in
    working-resolution pixels.
    """

    top_k: int = 5
    ransac_px: float = 4.0
    min_inliers: int = 100
    min_inlier_ratio: float = 0.1
    min_pose_inliers: int = 12
    ratio: float = 0.8
    pose_matching: str = "mahalanobis"
    mahalanobis_threshold: float = 40.0
    variance_prior: float = 1.0
    pose_ratio: float = 0.8
    pose_ransac_px: float = 4.0
    pose_neighbours: int = 10
    seed: int = 0


#: Inlier pairs returned for drawing at most (evenly spaced over the inliers).
MAX_RETURNED_INLIERS = 300


class Localizer:
    """Answers "where was this taken?" against one opened database (thread-compatible reads)."""

    def __init__(self, database: LocalizationDatabase, config: LocalizeConfig = LocalizeConfig()):
        if config.pose_matching not in ("mahalanobis", "ratio"):
            raise InputError(
                f"pose_matching must be 'mahalanobis' or 'ratio', not {config.pose_matching!r}",
                field="pose_matching",
            )
        self.database = database
        self.config = config
        self.index_config = database.config
        self.inverted_file = InvertedFile(database.tfidf, database.idf)
        self._graph = self._stored_graph(database)
        self._prepare_points()

    @staticmethod
    def _stored_graph(database: LocalizationDatabase):  # noqa: ANN205 - csr_matrix | None
        """The similarity graph's adjacency, for the pose's neighbour images; None without one.

        A database can have no edge at all (one place whose words all occur in every image: every
        idf and so every similarity is 0); it still localizes, with the seed image alone."""
        if not len(database.image_names):
            return None
        try:
            return database.similarity_graph().adjacency
        except InputError:
            return None

    def _prepare_points(self) -> None:
        """Unit mean descriptors and vocabulary cells of the points, and the points per image."""
        db = self.database
        model = db.model
        self._point_unit = self._point_cells = self._image_points = None
        if model is not None and model.num_points:
            # Eq. (6) needs a variance: points seen at least twice.
            self._usable = db.points.num_observations >= 2
            self._point_unit = descriptors_unit(db.points.mean)
            self._point_cells = db.vocabulary.assign_cells(self._point_unit)
            name_to_index = db.images.index_by_name
            ids = np.array(sorted(model.images), dtype=np.int64)
            index_of_id = np.array([name_to_index[model.images[int(i)].name] for i in ids])
            image_of_obs = index_of_id[np.searchsorted(ids, np.asarray(model.obs_image_id))]
            order = np.argsort(image_of_obs, kind="stable")
            bounds = np.searchsorted(image_of_obs[order], np.arange(len(db.image_names) + 1))
            obs_point = np.asarray(model.obs_point, dtype=np.int64)[order]
            self._image_points = [
                obs_point[bounds[i] : bounds[i + 1]] for i in range(len(db.image_names))
            ]

    def localize(
        self, image: Path | bytes, *, name: str | None = None, inlier_keypoints: bool = False
    ) -> dict:
        """Localize one photo (a path or encoded bytes). Returns the issue's JSON object:
        ``image``, ``location``, ``match`` (image, score, inliers, inlier_ratio) or None, ``pose``
        (qvec, tvec cam_from_world, center, inliers) or None, ``timing_ms`` per stage and total.

        With ``inlier_keypoints`` the match also holds ``inlier_keypoints``: the homography
        inliers as ``query`` and ``database`` ``(I, 2)`` pixel positions in each photo's original
        size (``query_size``, ``database_size``: width, height), at most
        :data:`MAX_RETURNED_INLIERS` of them, for drawing the matches."""
        label = name if name is not None else (str(image) if isinstance(image, Path) else "query")
        started = time.perf_counter()
        cfg = self.index_config
        with single_threaded():
            features = image_features(
                image,
                name=label,
                max_size=cfg.max_size,
                max_features=cfg.max_features,
                max_pixels=cfg.max_pixels,
            )
        features_ms = (time.perf_counter() - started) * 1000.0
        result = self.localize_features(features, name=label, inlier_keypoints=inlier_keypoints)
        result["timing_ms"] = {
            "features": round(features_ms, 2),
            **result["timing_ms"],
            "total": round((time.perf_counter() - started) * 1000.0, 2),
        }
        return result

    def localize_features(
        self, features: ImageFeatures, *, name: str, inlier_keypoints: bool = False
    ) -> dict:
        """Localize from already extracted features (see :meth:`localize`)."""
        # One query is a stream of small matrix products: BLAS threads only add contention
        # (measured 6x slower with OpenBLAS's default threads on a loaded 2-core machine).
        with single_threaded():
            return self._localize_features(features, name=name, inlier_keypoints=inlier_keypoints)

    def localize_database(self, queries: LocalizationDatabase) -> list[dict]:
        """Localize every image of another database from its stored features and visual words.

        The words are only meaningful with the same vocabulary: InputError otherwise.
        """
        self.database.check_same_vocabulary(queries)
        results = []
        with single_threaded():
            for i, name in enumerate(queries.image_names):
                span = queries.images.span(i)
                results.append(
                    self._localize_features(
                        queries.image_features(i),
                        name=name,
                        quantized=(queries.images.words[span], queries.images.cells[span]),
                    )
                )
        return results

    def _localize_features(
        self,
        features: ImageFeatures,
        *,
        name: str,
        quantized: tuple[np.ndarray, np.ndarray] | None = None,
        inlier_keypoints: bool = False,
    ) -> dict:
        timing: dict[str, float] = {}
        clock = time.perf_counter()
        db = self.database
        cfg = self.config
        unit = descriptors_unit(features.descriptors)

        words, cells = quantized if quantized is not None else db.vocabulary.assign(unit)
        scores = self.inverted_file.score(words) if len(words) else np.zeros(len(db.image_names))
        k = min(cfg.top_k, len(scores))
        # Zero scores stay candidates: in a small database of one place every word can occur in
        # every image, so every idf (log N / N_w) and every score is 0 while the photos match.
        # Verification, not retrieval, decides; a query without features has no candidate.
        has_words = len(words) > 0
        candidates = (
            np.argsort(-scores, kind="stable")[:k] if k and has_words else np.zeros(0, np.int64)
        )
        now = time.perf_counter()
        timing["retrieval"] = (now - clock) * 1000.0
        clock = now

        query_scale = self._working_scale(features.width, features.height)
        best = None
        candidate_reports = []
        for index in candidates:
            span = db.images.span(int(index))
            train_unit = descriptors_unit(db.images.descriptors[span])
            pairs = match_in_cells(unit, cells, train_unit, db.images.cells[span], ratio=cfg.ratio)
            width, height = db.images.sizes[index]
            check = verify_homography(
                features.keypoints * query_scale,
                db.images.keypoints[span] * self._working_scale(int(width), int(height)),
                pairs,
                ransac_px=cfg.ransac_px,
                seed=cfg.seed,
                min_matches=cfg.min_inliers,
            )
            candidate_reports.append((int(index), check))
            qualifies = (
                check.inliers >= cfg.min_inliers and check.inlier_ratio > cfg.min_inlier_ratio
            )
            if qualifies and (best is None or check.inlier_ratio > best[1].inlier_ratio):
                best = (int(index), check)
        now = time.perf_counter()
        timing["verification"] = (now - clock) * 1000.0
        clock = now

        match = None
        location = None
        if best is not None:
            index, check = best
            location = db.locations[index]
            match = {
                "image": db.image_names[index],
                "score": round(float(scores[index]), 6),
                "inliers": int(check.inliers),
                "inlier_ratio": round(float(check.inlier_ratio), 4),
            }
            if inlier_keypoints:
                match["inlier_keypoints"] = self._inlier_keypoints(features, index, check)

        pose = None
        if db.model is not None:
            seeds = [best[0]] if best is not None else [int(i) for i in candidates]
            estimate, seed_index = self._pose(features, unit, cells, seeds)
            if estimate is not None:
                pose = estimate.to_dict()
                if location is None:
                    location = db.locations[seed_index]
        timing["pose"] = (time.perf_counter() - clock) * 1000.0
        total = sum(timing.values())
        timing = {key: round(value, 2) for key, value in timing.items()}
        timing["total"] = round(total, 2)
        return {
            "image": name,
            "location": location,
            "match": match,
            "pose": pose,
            "timing_ms": timing,
        }

    def _inlier_keypoints(self, features: ImageFeatures, index: int, check) -> dict:
        """The verified pairs of the match in original pixels (see :meth:`localize`)."""
        pairs = check.inlier_pairs
        if len(pairs) > MAX_RETURNED_INLIERS:
            pairs = pairs[np.linspace(0, len(pairs) - 1, MAX_RETURNED_INLIERS).astype(np.int64)]
        database_keypoints = self.database.images.keypoints[self.database.images.span(index)]
        width, height = (int(v) for v in self.database.images.sizes[index])
        return {
            "query": np.round(features.keypoints[pairs[:, 0]], 1).tolist(),
            "database": np.round(database_keypoints[pairs[:, 1]], 1).tolist(),
            "query_size": [int(features.width), int(features.height)],
            "database_size": [width, height],
        }

    def _working_scale(self, width: int, height: int) -> float:
        return min(1.0, self.index_config.max_size / max(width, height))

    def _neighbourhood(self, seed: int) -> np.ndarray:
        """The seed image and its most similar database images of the same place."""
        db = self.database
        if self._graph is None:
            return np.array([seed])
        row = self._graph.getrow(seed)
        same = np.array([db.locations[j] == db.locations[seed] for j in row.indices], bool)
        cols, vals = row.indices[same], row.data[same]
        top = cols[np.argsort(-vals, kind="stable")[: self.config.pose_neighbours]]
        return np.concatenate([[seed], top]).astype(np.int64)

    def _pose(self, features: ImageFeatures, unit: np.ndarray, cells: np.ndarray, seeds: list[int]):
        cfg = self.config
        if not seeds or len(features) == 0:
            return None, None
        if self._image_points is None:
            return None, None
        db = self.database
        for seed in seeds:
            images = self._neighbourhood(seed)
            point_rows = np.unique(np.concatenate([self._image_points[i] for i in images]))
            point_rows = point_rows[self._usable[point_rows]]
            if len(point_rows) < cfg.min_pose_inliers:
                continue
            pairs = match_2d_3d(
                features.descriptors,
                cells,
                _take(db.points, point_rows),
                self._point_unit[point_rows],
                self._point_cells[point_rows],
                method=cfg.pose_matching,
                mahalanobis_threshold=cfg.mahalanobis_threshold,
                variance_prior=cfg.variance_prior,
                ratio=cfg.pose_ratio,
            )
            if len(pairs) < cfg.min_pose_inliers:
                continue
            scale = self._working_scale(features.width, features.height)
            estimate = estimate_pose(
                features.keypoints[pairs[:, 0]].astype(np.float64),
                np.asarray(db.model.xyz)[point_rows[pairs[:, 1]]],
                width=features.width,
                height=features.height,
                focal_px=features.focal_px,
                ransac_px=cfg.pose_ransac_px / scale,
                min_inliers=cfg.min_pose_inliers,
                seed=cfg.seed,
            )
            if estimate is not None:
                return estimate, seed
        return None, None


def _take(points, rows: np.ndarray):
    from app.core.pose import PointDescriptors

    return PointDescriptors(points.mean[rows], points.variance[rows], points.num_observations[rows])
