"""Localizing a photo against a database: place recognition, then 6-DoF pose.

1. Features: SIFT as for the database (same max side, feature cap and pixel limit).
2. Retrieval: tf-idf scores against every database image (Havlena et al. Sec. 3.2), top ``top_k``.
3. Verification, per candidate: descriptor matching, then a two-view model by RANSAC
   (``verification``): the fundamental matrix by MAGSAC++ (default: any rigid scene) or the
   homography of Havlena et al. (``LocalizeConfig.paper()``).
4. Acceptance (``acceptance``):
   - "margin" (default): a place's support is the most inliers any of its candidates has; the
     best place is the answer when its support is at least ``min_inliers`` and at least
     ``place_margin`` times the support of the best *other* place. The wrong places' support is
     the query's own measure of what chance agreement scores, so the bar rises for a query with
     look-alike places and falls for a small or distant subject with no rival (docs/localization.md
     gives the calibration).
   - "paper": candidates with >= ``min_inliers`` inliers and an inlier ratio above
     ``min_inlier_ratio`` qualify; the highest ratio wins (Havlena et al. Sec. 3.2).
5. Pose (databases with 3D points only): 2D-3D matches (Park et al. Sec. 3.2, Eq. (6)) against
   the points seen by the matched image and its ``pose_neighbours`` most similar images of the
   same place; when that search fails or is thin (< ``thin_pose_inliers``), ratio-test matches
   against every point of the place (``global_matching``). pycolmap absolute pose, registered with
   at least ``min_pose_inliers``. With no verified place, a pose is 2D-3D verification: a place
   whose pose has >= ``place_pose_inliers`` inliers (and ``place_margin`` times the next place's)
   is the answer.

Every answer carries ``reason``: None when both the place and (for a database with 3D points)
the pose were found, else what was missing and by how much.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from app.core.database import LocalizationDatabase
from app.core.errors import InputError
from app.core.features import ImageFeatures, descriptors_unit, image_features
from app.core.pose import PoseEstimate, estimate_pose, match_2d_3d
from app.core.retrieval import InvertedFile
from app.core.verify import Verification, match_in_cells, verify_epipolar, verify_homography
from app.core.vocabulary import single_threaded

#: Inlier pairs returned for drawing at most (evenly spaced over the inliers).
MAX_RETURNED_INLIERS = 300

VERIFICATIONS = ("epipolar", "homography")
ACCEPTANCES = ("margin", "paper")
PRESETS = ("default", "paper")


@dataclass(frozen=True)
class LocalizeConfig:
    """Thresholds of place recognition and pose (module docstring).

    ``LocalizeConfig()`` is the default; ``LocalizeConfig.paper()`` the rule of Havlena et al.
    ``ratio``: Lowe's ratio for image-image matches; ``ransac_px``: the two-view RANSAC threshold
    in working-resolution pixels; ``pose_matching``: "mahalanobis" (Park et al. Eq. (6),
    threshold ``mahalanobis_threshold`` with covariance C + ``variance_prior`` I) or "ratio"
    (``pose_ratio``) for the neighbourhood search; the whole-place search always uses the ratio
    test (``pose_ratio``); ``pose_ransac_px``: absolute-pose RANSAC threshold in
    working-resolution pixels. ``first_candidates`` and ``decisive_margin``: the shortlist is
    verified in a first batch of that many and the rest only while the leading place's support
    is below ``decisive_margin`` x max(``min_inliers``, the best rival's) (see
    ``Localizer._verify_candidates``). ``min_query_features``: a query with fewer SIFT features
    is extracted again at a lower contrast threshold (:func:`app.core.features.extract_sift`).
    """

    verification: str = "epipolar"
    acceptance: str = "margin"
    top_k: int = 20
    first_candidates: int = 5
    decisive_margin: float = 4.0
    ransac_px: float = 1.5
    min_inliers: int = 15
    min_inlier_ratio: float = 0.0
    place_margin: float = 1.5
    min_pose_inliers: int = 12
    place_pose_inliers: int = 30
    thin_pose_inliers: int = 50
    global_matching: bool = True
    ratio: float = 0.8
    pose_matching: str = "mahalanobis"
    mahalanobis_threshold: float = 40.0
    variance_prior: float = 1.0
    pose_ratio: float = 0.8
    pose_ransac_px: float = 4.0
    pose_neighbours: int = 10
    min_query_features: int = 1000
    seed: int = 0

    @classmethod
    def paper(cls, **changes: object) -> LocalizeConfig:
        """Havlena et al. Sec. 3.2: homography, 4 px, >= 100 inliers, inlier ratio > 10 %, the
        top 5 candidates, the highest inlier ratio wins; pose from the neighbourhood only."""
        return replace(
            cls(
                verification="homography",
                acceptance="paper",
                top_k=5,
                ransac_px=4.0,
                min_inliers=100,
                min_inlier_ratio=0.1,
                global_matching=False,
                min_query_features=0,
            ),
            **changes,
        )

    @classmethod
    def preset(cls, name: str, **changes: object) -> LocalizeConfig:
        """``"default"`` or ``"paper"``, with ``changes`` (e.g. ``top_k``) applied."""
        if name == "paper":
            return cls.paper(**changes)
        if name == "default":
            return replace(cls(), **changes)
        raise InputError(
            f"verification must be one of {', '.join(PRESETS)}, not {name!r}", field="verification"
        )

    def validate(self) -> None:
        """InputError naming the field for a choice or a number out of range."""
        for field, value, accepted in (
            ("pose_matching", self.pose_matching, ("mahalanobis", "ratio")),
            ("verification", self.verification, VERIFICATIONS),
            ("acceptance", self.acceptance, ACCEPTANCES),
        ):
            if value not in accepted:
                raise InputError(
                    f"{field} must be one of {', '.join(accepted)}, not {value!r}", field=field
                )
        for field in ("top_k", "min_inliers", "min_pose_inliers"):
            if getattr(self, field) < 1:
                raise InputError(f"{field} must be at least 1", field=field)


@dataclass(frozen=True)
class _Candidate:
    index: int
    check: Verification


@dataclass(frozen=True)
class _PlaceDecision:
    """The verified place (None when rejected), the winning candidate and why not."""

    location: str | None
    candidate: _Candidate | None
    reason: str | None
    ranked: list[_Candidate]  # verified candidates, the most inliers first


class Localizer:
    """Answers "where was this taken?" against one opened database (thread-safe reads)."""

    def __init__(self, database: LocalizationDatabase, config: LocalizeConfig = LocalizeConfig()):
        config.validate()
        self.database = database
        self.config = config
        self.index_config = database.config
        self.inverted_file = InvertedFile(database.tfidf, database.idf)
        self._graph = self._stored_graph(database)
        self._place_indexes: dict[str, tuple[np.ndarray, object]] = {}
        self._place_point_rows: dict[str, np.ndarray] = {}
        self._index_lock = threading.RLock()  # _place_index calls _place_rows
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
        """Unit mean descriptors and vocabulary cells of the points, the points per image and
        the place of each point (the place of its first observation)."""
        db = self.database
        model = db.model
        self._point_unit = self._point_cells = self._image_points = None
        self._point_place = None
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
            place_ids = {place: i for i, place in enumerate(sorted(set(db.locations)))}
            image_place = np.array([place_ids[p] for p in db.locations], dtype=np.int64)
            point_place = np.full(model.num_points, -1, np.int64)
            point_place[obs_point[::-1]] = image_place[image_of_obs[order][::-1]]
            self._place_ids = place_ids
            self._point_place = point_place

    @property
    def has_points(self) -> bool:
        return self._image_points is not None

    def localize(
        self, image: Path | bytes, *, name: str | None = None, inlier_keypoints: bool = False
    ) -> dict:
        """Localize one photo (a path or encoded bytes). Returns ``image``, ``location``,
        ``match`` (image, score, inliers, inlier_ratio, runner_up) or None, ``pose`` (qvec, tvec
        cam_from_world, center, inliers, focal_px) or None, ``reason`` (None, or what is missing)
        and ``timing_ms`` per stage and total.

        With ``inlier_keypoints`` the match also holds ``inlier_keypoints``: the two-view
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
                min_features=self.config.min_query_features,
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
        candidates = (
            np.argsort(-scores, kind="stable")[:k] if k and len(words) else np.zeros(0, np.int64)
        )
        now = time.perf_counter()
        timing["retrieval"] = (now - clock) * 1000.0
        clock = now

        verified = self._verify_candidates(features, unit, cells, candidates)
        if len(features) == 0:
            decision = _PlaceDecision(None, None, "the photo has no features", [])
        elif not len(db.image_names):
            decision = _PlaceDecision(None, None, "the database has no images", [])
        else:
            decision = self._decide_place(verified)
        now = time.perf_counter()
        timing["verification"] = (now - clock) * 1000.0
        clock = now

        location = decision.location
        pose, pose_reason = None, None
        if db.model is None or not self.has_points:
            pose_reason = "this database has no 3D points"
        elif len(features) == 0:
            pose_reason = None
        else:
            pose, pose_place, pose_reason = self._pose_for(features, unit, cells, decision)
            if location is None and pose_place is not None:
                location = pose_place
        timing["pose"] = (time.perf_counter() - clock) * 1000.0

        match = None
        if decision.candidate is not None and location == decision.location:
            index, check = decision.candidate.index, decision.candidate.check
            match = {
                "image": db.image_names[index],
                "score": round(float(scores[index]), 6),
                "inliers": int(check.inliers),
                "inlier_ratio": round(float(check.inlier_ratio), 4),
                "runner_up": self._runner_up(decision),
            }
            if inlier_keypoints:
                match["inlier_keypoints"] = self._inlier_keypoints(features, index, check)
        reasons = []
        if location is None:
            reasons.append(decision.reason or "no place verified")
        if pose is None and pose_reason:
            reasons.append(pose_reason)
        total = sum(timing.values())
        timing = {key: round(value, 2) for key, value in timing.items()}
        timing["total"] = round(total, 2)
        return {
            "image": name,
            "location": location,
            "match": match,
            "pose": pose.to_dict() if pose is not None else None,
            "reason": "; ".join(reasons) if reasons else None,
            "timing_ms": timing,
        }

    # ---------------------------------------------------------------------------------------
    # Place recognition

    def _verify_candidates(
        self, features: ImageFeatures, unit: np.ndarray, cells: np.ndarray, candidates: np.ndarray
    ) -> list[_Candidate]:
        """Tentative matches (the cheap pre-filter), then two-view RANSAC only where its outcome
        can change the decision; candidates in batches of ``first_candidates`` then the rest.

        A candidate cannot have more inliers than tentative matches. Under the margin rule, a
        batch is verified in decreasing order of matches, and RANSAC is skipped (the candidate
        keeps 0 inliers) when its matches cannot raise its place's support, or when its place is
        not the leading one and even all its matches, times ``place_margin``, stay below the
        leader's support (it can neither win nor veto): the same decision as verifying all.
        After the first batch, the rest of the shortlist is matched only when the leader is not
        yet decisive: support below ``decisive_margin`` x max(``min_inliers``, the best rival
        support so far). Under the paper's rule all ``top_k`` are verified, and a candidate with
        fewer matches than ``min_inliers`` cannot qualify.
        """
        db = self.database
        cfg = self.config
        query_xy = features.keypoints * self._working_scale(features.width, features.height)
        verify = verify_epipolar if cfg.verification == "epipolar" else verify_homography
        support: dict[str, int] = {}
        leader = None
        verified: list[_Candidate] = []
        batches = [candidates]
        if cfg.acceptance == "margin":
            batches = [candidates[: cfg.first_candidates], candidates[cfg.first_candidates :]]
        for batch in batches:
            if leader is not None:
                rival = max((v for p, v in support.items() if p != leader), default=0)
                if support[leader] >= cfg.decisive_margin * max(cfg.min_inliers, rival):
                    break
            tentative = []
            for index in (int(i) for i in batch):
                span = db.images.span(index)
                train_unit = descriptors_unit(db.images.descriptors[span])
                pairs = match_in_cells(
                    unit, cells, train_unit, db.images.cells[span], ratio=cfg.ratio
                )
                tentative.append((index, pairs))
            for index, pairs in sorted(tentative, key=lambda t: (-len(t[1]), t[0])):
                place = db.locations[index]
                matches = len(pairs)
                if cfg.acceptance == "paper":
                    skip = matches < cfg.min_inliers
                else:
                    skip = matches <= support.get(place, 0) or (
                        leader is not None
                        and place != leader
                        and cfg.place_margin * matches < support[leader]
                    )
                if skip:
                    verified.append(_Candidate(index, Verification(matches, 0, 0.0, pairs[:0])))
                    continue
                width, height = db.images.sizes[index]
                train_xy = db.images.keypoints[db.images.span(index)] * self._working_scale(
                    int(width), int(height)
                )
                check = verify(query_xy, train_xy, pairs, ransac_px=cfg.ransac_px, seed=cfg.seed)
                verified.append(_Candidate(index, check))
                if check.inliers > support.get(place, 0):
                    support[place] = check.inliers
                    if leader is None or support[place] > support[leader]:
                        leader = place
        return verified

    def _decide_place(self, verified: list[_Candidate]) -> _PlaceDecision:
        cfg = self.config
        locations = self.database.locations
        ranked = sorted(verified, key=lambda c: (-c.check.inliers, c.index))
        if not ranked:
            return _PlaceDecision(None, None, "no database image shares a visual word", ranked)
        if cfg.acceptance == "paper":
            qualifying = [
                c
                for c in verified
                if c.check.inliers >= cfg.min_inliers
                and c.check.inlier_ratio > cfg.min_inlier_ratio
            ]
            if qualifying:
                best = max(qualifying, key=lambda c: c.check.inlier_ratio)
                return _PlaceDecision(locations[best.index], best, None, ranked)
            top = ranked[0]
            return _PlaceDecision(
                None,
                None,
                f"best candidate {self._name(top)}: {top.check.inliers} inliers "
                f"(ratio {top.check.inlier_ratio:.2f}), needs {cfg.min_inliers} and ratio > "
                f"{cfg.min_inlier_ratio:g}",
                ranked,
            )
        best = ranked[0]
        rival = next((c for c in ranked if locations[c.index] != locations[best.index]), None)
        rival_support = rival.check.inliers if rival is not None else 0
        needed = max(cfg.min_inliers, math.floor(cfg.place_margin * rival_support) + 1)
        if best.check.inliers >= needed:
            return _PlaceDecision(locations[best.index], best, None, ranked)
        if needed > cfg.min_inliers:
            why = (
                f"best candidate {self._name(best)}: {best.check.inliers} inliers, needs "
                f"{needed} ({cfg.place_margin:g}x the {rival_support} of the best other place, "
                f"{self._name(rival)})"
            )
        else:
            why = f"best candidate {self._name(best)}: {best.check.inliers} inliers, needs {needed}"
        return _PlaceDecision(None, None, why, ranked)

    def _inlier_keypoints(self, features: ImageFeatures, index: int, check: Verification) -> dict:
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

    def _runner_up(self, decision: _PlaceDecision) -> dict | None:
        """The best other place's support: how far the answer was from ambiguous."""
        locations = self.database.locations
        winner = locations[decision.candidate.index]
        rival = next((c for c in decision.ranked if locations[c.index] != winner), None)
        if rival is None or rival.check.inliers == 0:
            return None
        return {"place": locations[rival.index], "inliers": int(rival.check.inliers)}

    def _name(self, candidate: _Candidate | None) -> str:
        return self.database.image_names[candidate.index] if candidate is not None else "-"

    def _working_scale(self, width: int, height: int) -> float:
        return min(1.0, self.index_config.max_size / max(width, height))

    # ---------------------------------------------------------------------------------------
    # Pose

    def _pose_for(
        self, features: ImageFeatures, unit: np.ndarray, cells: np.ndarray, decision: _PlaceDecision
    ) -> tuple[PoseEstimate | None, str | None, str | None]:
        """(pose, place the pose verifies when no place was verified, reason when no pose)."""
        cfg = self.config
        locations = self.database.locations
        if decision.location is not None:
            estimate, why = self._pose_in_place(features, unit, cells, decision.candidate.index)
            return estimate, None, why
        # No verified place: the best candidate of each of the best places in turn (2D-3D
        # verification); in the paper's rule, every top candidate in turn (Havlena et al.).
        seeds: list[int] = []
        for candidate in decision.ranked:
            if cfg.acceptance == "paper" or all(
                locations[candidate.index] != locations[s] for s in seeds
            ):
                seeds.append(candidate.index)
        if cfg.acceptance == "paper":
            for seed in seeds:
                estimate, why = self._pose_in_place(features, unit, cells, seed)
                if estimate is not None:
                    return estimate, locations[seed], None
            return None, None, why if seeds else "no candidate to pose against"
        tried: list[tuple[PoseEstimate | None, int, str | None]] = []
        for seed in seeds[:2]:
            estimate, why = self._pose_in_place(features, unit, cells, seed)
            tried.append((estimate, seed, why))
        if not tried:
            return None, None, "no candidate to pose against"
        tried.sort(key=lambda t: -(t[0].inliers if t[0] is not None else 0))
        estimate, seed, why = tried[0]
        runner_up = tried[1][0].inliers if len(tried) > 1 and tried[1][0] is not None else 0
        if estimate is None:
            return None, None, why
        needed = max(cfg.place_pose_inliers, math.floor(cfg.place_margin * runner_up) + 1)
        if estimate.inliers >= needed:
            return estimate, locations[seed], None
        return (
            None,
            None,
            f"pose in {locations[seed]}: {estimate.inliers} inliers, needs {needed} to verify "
            "the place without an image match",
        )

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

    def _pose_in_place(
        self, features: ImageFeatures, unit: np.ndarray, cells: np.ndarray, seed: int
    ) -> tuple[PoseEstimate | None, str | None]:
        """The pose from the seed's neighbourhood and, when that fails or is thin, from every
        point of the seed's place; (estimate, None) or (None, reason)."""
        cfg = self.config
        db = self.database
        place = db.locations[seed]
        if not len(self._place_rows(place)):
            # A place without a model in a database where other places have one.
            return None, f"pose: {place} has no 3D points in this database"
        images = self._neighbourhood(seed)
        point_rows = np.unique(np.concatenate([self._image_points[i] for i in images]))
        point_rows = point_rows[self._usable[point_rows]]
        local, local_matches = None, 0
        local_pairs = np.zeros((0, 2), np.int64)
        if len(point_rows) >= cfg.min_pose_inliers:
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
            local_matches = len(pairs)
            local_pairs = np.column_stack([pairs[:, 0], point_rows[pairs[:, 1]]])
            local = self._estimate(features, local_pairs)
        best, matches = local, local_matches
        if cfg.global_matching and (local is None or local.inliers < cfg.thin_pose_inliers):
            rows, pairs = self._match_place(unit, place)
            # The two searches find different true matches (Eq. (6) around the matched image,
            # the ratio test against the whole place): one RANSAC over both has the most
            # inliers to find, which a reduced database's few points need.
            both = np.unique(
                np.vstack([local_pairs, np.column_stack([pairs[:, 0], rows[pairs[:, 1]]])]),
                axis=0,
            )
            found = self._estimate(features, both)
            if found is not None and (best is None or found.inliers > best.inliers):
                best = found
            matches = max(matches, len(both))
        if best is not None and best.inliers >= cfg.min_pose_inliers:
            return best, None
        if matches < cfg.min_pose_inliers:
            return None, f"pose: {matches} 2D-3D matches in {place}, needs {cfg.min_pose_inliers}"
        return (
            None,
            f"pose: no pose with {cfg.min_pose_inliers} inliers from {matches} 2D-3D matches "
            f"in {place}",
        )

    def _estimate(self, features: ImageFeatures, pairs: np.ndarray) -> PoseEstimate | None:
        """Absolute pose from (M, 2) pairs (query feature, point row of the model)."""
        cfg = self.config
        if len(pairs) < cfg.min_pose_inliers:
            return None
        scale = self._working_scale(features.width, features.height)
        return estimate_pose(
            features.keypoints[pairs[:, 0]].astype(np.float64),
            np.asarray(self.database.model.xyz)[pairs[:, 1]],
            width=features.width,
            height=features.height,
            focal_px=features.focal_px,
            ransac_px=cfg.pose_ransac_px / scale,
            min_inliers=cfg.min_pose_inliers,
            seed=cfg.seed,
        )

    def _match_place(self, unit: np.ndarray, place: str) -> tuple[np.ndarray, np.ndarray]:
        """Ratio-test matches of the query's unit descriptors against every usable point of
        ``place``: (point rows, (M, 2) pairs (query feature, position in rows))."""
        rows, index = self._place_index(place)
        if len(rows) < 2 or len(unit) == 0:
            return rows, np.zeros((0, 2), np.int64)
        distances, nearest = index.search(np.ascontiguousarray(unit, dtype=np.float32), 2)
        # Squared L2 distances of unit vectors: Lowe's ratio on distances, squared.
        keep = (nearest[:, 1] >= 0) & (
            distances[:, 0] < self.config.pose_ratio**2 * distances[:, 1]
        )
        query = np.flatnonzero(keep)
        return rows, np.column_stack([query, nearest[query, 0]]).astype(np.int64)

    def _place_rows(self, place: str) -> np.ndarray:
        """The rows of ``place``'s usable points (seen at least twice), computed once."""
        with self._index_lock:
            rows = self._place_point_rows.get(place)
            if rows is None:
                usable = self._usable & (self._point_place == self._place_ids.get(place, -2))
                rows = self._place_point_rows[place] = np.flatnonzero(usable)
            return rows

    def _place_index(self, place: str) -> tuple[np.ndarray, object]:
        """An approximate nearest-neighbour index (faiss HNSW) over the place's usable points'
        unit mean descriptors, built on first use; faiss searches are thread-safe."""
        with self._index_lock:
            cached = self._place_indexes.get(place)
            if cached is not None:
                return cached
            import faiss

            rows = self._place_rows(place)
            index = faiss.IndexHNSWFlat(self._point_unit.shape[1], 32)
            index.hnsw.efConstruction = 64
            index.hnsw.efSearch = 64
            with single_threaded():
                index.add(np.ascontiguousarray(self._point_unit[rows], dtype=np.float32))
            self._place_indexes[place] = (rows, index)
            return rows, index


def _take(points, rows: np.ndarray):
    from app.core.pose import PointDescriptors

    return PointDescriptors(points.mean[rows], points.variance[rows], points.num_observations[rows])
