from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..types import UNSET, Unset
from typing import cast

if TYPE_CHECKING:
  from ..models.database_size import DatabaseSize
  from ..models.quartiles import Quartiles
  from ..models.version_evaluation_alignment_type_0 import VersionEvaluationAlignmentType0
  from ..models.version_evaluation_per_query_item import VersionEvaluationPerQueryItem
  from ..models.version_evaluation_timing_ms import VersionEvaluationTimingMs





T = TypeVar("T", bound="VersionEvaluation")



@_attrs_define
class VersionEvaluation:
    """ Havlena et al. Tables 1, 2 and 4 for one version: place recognition counts (they add up to
    ``queries``), registered poses, pose errors after a similarity alignment, query times.

        Attributes:
            database (str):
            version (int):
            size (DatabaseSize):
            queries (int):
            correctly_localized (int): Verified match in the query's own place.
            wrongly_localized (int): Verified match in another place.
            not_localized (int): No candidate passed verification.
            registered (int): Queries with a pose of at least `min_inliers` inliers.
            min_registered_inliers (int):
            with_ground_truth (int | None): Registered queries compared with the ground truth (null without one).
            position_error (None | Quartiles): Camera centre errors in the ground truth's units, after aligning the
                version's model onto the ground truth by a similarity (Umeyama).
            rotation_error_deg (None | Quartiles):
            alignment (None | VersionEvaluationAlignmentType0): `images` used for the alignment, its `scale` and residual
                `rms`.
            timing_ms (VersionEvaluationTimingMs): Per stage (`features`, `retrieval`, `verification`, `pose`, `total`):
                `p50`, `p90`, `p99`, `mean` in milliseconds.
            per_query (list[VersionEvaluationPerQueryItem]): One entry per query: image, expected_location, location,
                outcome, match, pose, registered, pose_inliers, position_error, rotation_error_deg, timing_ms.
            localized_unlabelled (int | Unset): Localized queries without an expected place. Default: 0.
     """

    database: str
    version: int
    size: DatabaseSize
    queries: int
    correctly_localized: int
    wrongly_localized: int
    not_localized: int
    registered: int
    min_registered_inliers: int
    with_ground_truth: int | None
    position_error: None | Quartiles
    rotation_error_deg: None | Quartiles
    alignment: None | VersionEvaluationAlignmentType0
    timing_ms: VersionEvaluationTimingMs
    per_query: list[VersionEvaluationPerQueryItem]
    localized_unlabelled: int | Unset = 0
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        from ..models.database_size import DatabaseSize # noqa: PLC0415
        from ..models.quartiles import Quartiles # noqa: PLC0415
        from ..models.version_evaluation_alignment_type_0 import VersionEvaluationAlignmentType0 # noqa: PLC0415
        from ..models.version_evaluation_per_query_item import VersionEvaluationPerQueryItem # noqa: PLC0415
        from ..models.version_evaluation_timing_ms import VersionEvaluationTimingMs # noqa: PLC0415
        database = self.database

        version = self.version

        size = self.size.to_dict()

        queries = self.queries

        correctly_localized = self.correctly_localized

        wrongly_localized = self.wrongly_localized

        not_localized = self.not_localized

        registered = self.registered

        min_registered_inliers = self.min_registered_inliers

        with_ground_truth: int | None
        with_ground_truth = self.with_ground_truth

        position_error: dict[str, Any] | None
        if isinstance(self.position_error, Quartiles):
            position_error = self.position_error.to_dict()
        else:
            position_error = self.position_error

        rotation_error_deg: dict[str, Any] | None
        if isinstance(self.rotation_error_deg, Quartiles):
            rotation_error_deg = self.rotation_error_deg.to_dict()
        else:
            rotation_error_deg = self.rotation_error_deg

        alignment: dict[str, Any] | None
        if isinstance(self.alignment, VersionEvaluationAlignmentType0):
            alignment = self.alignment.to_dict()
        else:
            alignment = self.alignment

        timing_ms = self.timing_ms.to_dict()

        per_query = []
        for per_query_item_data in self.per_query:
            per_query_item = per_query_item_data.to_dict()
            per_query.append(per_query_item)



        localized_unlabelled = self.localized_unlabelled


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "database": database,
            "version": version,
            "size": size,
            "queries": queries,
            "correctly_localized": correctly_localized,
            "wrongly_localized": wrongly_localized,
            "not_localized": not_localized,
            "registered": registered,
            "min_registered_inliers": min_registered_inliers,
            "with_ground_truth": with_ground_truth,
            "position_error": position_error,
            "rotation_error_deg": rotation_error_deg,
            "alignment": alignment,
            "timing_ms": timing_ms,
            "per_query": per_query,
        })
        if localized_unlabelled is not UNSET:
            field_dict["localized_unlabelled"] = localized_unlabelled

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        from ..models.database_size import DatabaseSize # noqa: PLC0415
        from ..models.quartiles import Quartiles # noqa: PLC0415
        from ..models.version_evaluation_alignment_type_0 import VersionEvaluationAlignmentType0 # noqa: PLC0415
        from ..models.version_evaluation_per_query_item import VersionEvaluationPerQueryItem # noqa: PLC0415
        from ..models.version_evaluation_timing_ms import VersionEvaluationTimingMs # noqa: PLC0415
        d = dict(src_dict)
        database = d.pop("database")

        version = d.pop("version")

        size = DatabaseSize.from_dict(d.pop("size"))




        queries = d.pop("queries")

        correctly_localized = d.pop("correctly_localized")

        wrongly_localized = d.pop("wrongly_localized")

        not_localized = d.pop("not_localized")

        registered = d.pop("registered")

        min_registered_inliers = d.pop("min_registered_inliers")

        def _parse_with_ground_truth(data: object) -> int | None:
            if data is None:
                return data
            return cast(int | None, data)

        with_ground_truth = _parse_with_ground_truth(d.pop("with_ground_truth"))


        def _parse_position_error(data: object) -> None | Quartiles:
            if data is None:
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                position_error_type_0 = Quartiles.from_dict(data)



                return position_error_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | Quartiles, data)

        position_error = _parse_position_error(d.pop("position_error"))


        def _parse_rotation_error_deg(data: object) -> None | Quartiles:
            if data is None:
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                rotation_error_deg_type_0 = Quartiles.from_dict(data)



                return rotation_error_deg_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | Quartiles, data)

        rotation_error_deg = _parse_rotation_error_deg(d.pop("rotation_error_deg"))


        def _parse_alignment(data: object) -> None | VersionEvaluationAlignmentType0:
            if data is None:
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                alignment_type_0 = VersionEvaluationAlignmentType0.from_dict(data)



                return alignment_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | VersionEvaluationAlignmentType0, data)

        alignment = _parse_alignment(d.pop("alignment"))


        timing_ms = VersionEvaluationTimingMs.from_dict(d.pop("timing_ms"))




        per_query = []
        _per_query = d.pop("per_query")
        for per_query_item_data in (_per_query):
            per_query_item = VersionEvaluationPerQueryItem.from_dict(per_query_item_data)



            per_query.append(per_query_item)


        localized_unlabelled = d.pop("localized_unlabelled", UNSET)

        version_evaluation = cls(
            database=database,
            version=version,
            size=size,
            queries=queries,
            correctly_localized=correctly_localized,
            wrongly_localized=wrongly_localized,
            not_localized=not_localized,
            registered=registered,
            min_registered_inliers=min_registered_inliers,
            with_ground_truth=with_ground_truth,
            position_error=position_error,
            rotation_error_deg=rotation_error_deg,
            alignment=alignment,
            timing_ms=timing_ms,
            per_query=per_query,
            localized_unlabelled=localized_unlabelled,
        )


        version_evaluation.additional_properties = d
        return version_evaluation

    @property
    def additional_keys(self) -> list[str]:
        return list(self.additional_properties.keys())

    def __getitem__(self, key: str) -> Any:
        return self.additional_properties[key]

    def __setitem__(self, key: str, value: Any) -> None:
        self.additional_properties[key] = value

    def __delitem__(self, key: str) -> None:
        del self.additional_properties[key]

    def __contains__(self, key: str) -> bool:
        return key in self.additional_properties
