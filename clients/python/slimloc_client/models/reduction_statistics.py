from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..models.reduction_kind import ReductionKind
from ..models.reduction_method import ReductionMethod
from ..types import UNSET, Unset
from typing import cast

if TYPE_CHECKING:
  from ..models.database_stats import DatabaseStats
  from ..models.keyframe_statistics import KeyframeStatistics
  from ..models.point_statistics import PointStatistics
  from ..models.reduction_statistics_params_type_0 import ReductionStatisticsParamsType0





T = TypeVar("T", bound="ReductionStatistics")



@_attrs_define
class ReductionStatistics:
    """ What a reduction did (``app.core.reduce.reduce_database``): sizes before and after, the
    proven lower bound and optimality of the last stage, and each stage's own numbers. Every
    reduction writes them all; each may be absent from a version published otherwise.

        Attributes:
            kind (None | ReductionKind | Unset): The kind that ran.
            method (None | ReductionMethod | Unset): The method that ran.
            params (None | ReductionStatisticsParamsType0 | Unset): The core parameters, as the job ran them.
            before (DatabaseStats | None | Unset): The dataset's full database.
            after (DatabaseStats | None | Unset): The published version.
            after_keyframes (DatabaseStats | None | Unset): `both` only: the keyframes' database, before its points.
            lower_bound (float | None | Unset): The last stage's proven lower bound (keyframes, or points for `points` and
                `both`).
            optimal (bool | None | Unset): Whether the last stage is proven optimal.
            runtime_s (float | None | Unset): Seconds the core ran.
            keyframes (KeyframeStatistics | None | Unset): The keyframe stage (`keyframes`, `both`).
            points (None | PointStatistics | Unset): The point stage (`points`, `both`).
     """

    kind: None | ReductionKind | Unset = UNSET
    method: None | ReductionMethod | Unset = UNSET
    params: None | ReductionStatisticsParamsType0 | Unset = UNSET
    before: DatabaseStats | None | Unset = UNSET
    after: DatabaseStats | None | Unset = UNSET
    after_keyframes: DatabaseStats | None | Unset = UNSET
    lower_bound: float | None | Unset = UNSET
    optimal: bool | None | Unset = UNSET
    runtime_s: float | None | Unset = UNSET
    keyframes: KeyframeStatistics | None | Unset = UNSET
    points: None | PointStatistics | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        from ..models.database_stats import DatabaseStats # noqa: PLC0415
        from ..models.keyframe_statistics import KeyframeStatistics # noqa: PLC0415
        from ..models.point_statistics import PointStatistics # noqa: PLC0415
        from ..models.reduction_statistics_params_type_0 import ReductionStatisticsParamsType0 # noqa: PLC0415
        kind: None | str | Unset
        if isinstance(self.kind, Unset):
            kind = UNSET
        elif isinstance(self.kind, ReductionKind):
            kind = self.kind.value
        else:
            kind = self.kind

        method: None | str | Unset
        if isinstance(self.method, Unset):
            method = UNSET
        elif isinstance(self.method, ReductionMethod):
            method = self.method.value
        else:
            method = self.method

        params: dict[str, Any] | None | Unset
        if isinstance(self.params, Unset):
            params = UNSET
        elif isinstance(self.params, ReductionStatisticsParamsType0):
            params = self.params.to_dict()
        else:
            params = self.params

        before: dict[str, Any] | None | Unset
        if isinstance(self.before, Unset):
            before = UNSET
        elif isinstance(self.before, DatabaseStats):
            before = self.before.to_dict()
        else:
            before = self.before

        after: dict[str, Any] | None | Unset
        if isinstance(self.after, Unset):
            after = UNSET
        elif isinstance(self.after, DatabaseStats):
            after = self.after.to_dict()
        else:
            after = self.after

        after_keyframes: dict[str, Any] | None | Unset
        if isinstance(self.after_keyframes, Unset):
            after_keyframes = UNSET
        elif isinstance(self.after_keyframes, DatabaseStats):
            after_keyframes = self.after_keyframes.to_dict()
        else:
            after_keyframes = self.after_keyframes

        lower_bound: float | None | Unset
        if isinstance(self.lower_bound, Unset):
            lower_bound = UNSET
        else:
            lower_bound = self.lower_bound

        optimal: bool | None | Unset
        if isinstance(self.optimal, Unset):
            optimal = UNSET
        else:
            optimal = self.optimal

        runtime_s: float | None | Unset
        if isinstance(self.runtime_s, Unset):
            runtime_s = UNSET
        else:
            runtime_s = self.runtime_s

        keyframes: dict[str, Any] | None | Unset
        if isinstance(self.keyframes, Unset):
            keyframes = UNSET
        elif isinstance(self.keyframes, KeyframeStatistics):
            keyframes = self.keyframes.to_dict()
        else:
            keyframes = self.keyframes

        points: dict[str, Any] | None | Unset
        if isinstance(self.points, Unset):
            points = UNSET
        elif isinstance(self.points, PointStatistics):
            points = self.points.to_dict()
        else:
            points = self.points


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
        })
        if kind is not UNSET:
            field_dict["kind"] = kind
        if method is not UNSET:
            field_dict["method"] = method
        if params is not UNSET:
            field_dict["params"] = params
        if before is not UNSET:
            field_dict["before"] = before
        if after is not UNSET:
            field_dict["after"] = after
        if after_keyframes is not UNSET:
            field_dict["after_keyframes"] = after_keyframes
        if lower_bound is not UNSET:
            field_dict["lower_bound"] = lower_bound
        if optimal is not UNSET:
            field_dict["optimal"] = optimal
        if runtime_s is not UNSET:
            field_dict["runtime_s"] = runtime_s
        if keyframes is not UNSET:
            field_dict["keyframes"] = keyframes
        if points is not UNSET:
            field_dict["points"] = points

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        from ..models.database_stats import DatabaseStats # noqa: PLC0415
        from ..models.keyframe_statistics import KeyframeStatistics # noqa: PLC0415
        from ..models.point_statistics import PointStatistics # noqa: PLC0415
        from ..models.reduction_statistics_params_type_0 import ReductionStatisticsParamsType0 # noqa: PLC0415
        d = dict(src_dict)
        def _parse_kind(data: object) -> None | ReductionKind | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                kind_type_0 = ReductionKind(data)



                return kind_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | ReductionKind | Unset, data)

        kind = _parse_kind(d.pop("kind", UNSET))


        def _parse_method(data: object) -> None | ReductionMethod | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                method_type_0 = ReductionMethod(data)



                return method_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | ReductionMethod | Unset, data)

        method = _parse_method(d.pop("method", UNSET))


        def _parse_params(data: object) -> None | ReductionStatisticsParamsType0 | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                params_type_0 = ReductionStatisticsParamsType0.from_dict(data)



                return params_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | ReductionStatisticsParamsType0 | Unset, data)

        params = _parse_params(d.pop("params", UNSET))


        def _parse_before(data: object) -> DatabaseStats | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                before_type_0 = DatabaseStats.from_dict(data)



                return before_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(DatabaseStats | None | Unset, data)

        before = _parse_before(d.pop("before", UNSET))


        def _parse_after(data: object) -> DatabaseStats | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                after_type_0 = DatabaseStats.from_dict(data)



                return after_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(DatabaseStats | None | Unset, data)

        after = _parse_after(d.pop("after", UNSET))


        def _parse_after_keyframes(data: object) -> DatabaseStats | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                after_keyframes_type_0 = DatabaseStats.from_dict(data)



                return after_keyframes_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(DatabaseStats | None | Unset, data)

        after_keyframes = _parse_after_keyframes(d.pop("after_keyframes", UNSET))


        def _parse_lower_bound(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        lower_bound = _parse_lower_bound(d.pop("lower_bound", UNSET))


        def _parse_optimal(data: object) -> bool | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(bool | None | Unset, data)

        optimal = _parse_optimal(d.pop("optimal", UNSET))


        def _parse_runtime_s(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        runtime_s = _parse_runtime_s(d.pop("runtime_s", UNSET))


        def _parse_keyframes(data: object) -> KeyframeStatistics | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                keyframes_type_0 = KeyframeStatistics.from_dict(data)



                return keyframes_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(KeyframeStatistics | None | Unset, data)

        keyframes = _parse_keyframes(d.pop("keyframes", UNSET))


        def _parse_points(data: object) -> None | PointStatistics | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                points_type_0 = PointStatistics.from_dict(data)



                return points_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | PointStatistics | Unset, data)

        points = _parse_points(d.pop("points", UNSET))


        reduction_statistics = cls(
            kind=kind,
            method=method,
            params=params,
            before=before,
            after=after,
            after_keyframes=after_keyframes,
            lower_bound=lower_bound,
            optimal=optimal,
            runtime_s=runtime_s,
            keyframes=keyframes,
            points=points,
        )


        reduction_statistics.additional_properties = d
        return reduction_statistics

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
