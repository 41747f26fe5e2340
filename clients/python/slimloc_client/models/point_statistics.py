from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..types import UNSET, Unset
from typing import cast






T = TypeVar("T", bound="PointStatistics")



@_attrs_define
class PointStatistics:
    """ The point stage (``slimloc reduce-points``' JSON, Park et al. Eqs. (3)-(5)): the kept
    model point ids and the solver's certificate. More fields may follow.

        Attributes:
            selected_points (list[int]): Model point ids kept.
            size (int): Number of points kept.
            points_total (int): Points of the model reduced.
            min_points (int): b: points each image must still see.
            objective (float | None): Value of the objective solved.
            lower_bound (float | None): Proven lower bound on its optimum.
            gap (float | None): Relative gap between objective and bound.
            optimal (bool): Whether the objective is proven optimal.
            status (str): The solver's status.
            method (str): The method that ran.
            grid (int | Unset): The spread grid used: each of an image's grid x grid cells kept ceil(min_points / grid^2) of
                its points (1: none, Park et al.'s problem). Default: 1.
            runtime_s (float | None | Unset):
     """

    selected_points: list[int]
    size: int
    points_total: int
    min_points: int
    objective: float | None
    lower_bound: float | None
    gap: float | None
    optimal: bool
    status: str
    method: str
    grid: int | Unset = 1
    runtime_s: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        selected_points = self.selected_points



        size = self.size

        points_total = self.points_total

        min_points = self.min_points

        objective: float | None
        objective = self.objective

        lower_bound: float | None
        lower_bound = self.lower_bound

        gap: float | None
        gap = self.gap

        optimal = self.optimal

        status = self.status

        method = self.method

        grid = self.grid

        runtime_s: float | None | Unset
        if isinstance(self.runtime_s, Unset):
            runtime_s = UNSET
        else:
            runtime_s = self.runtime_s


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "selected_points": selected_points,
            "size": size,
            "points_total": points_total,
            "min_points": min_points,
            "objective": objective,
            "lower_bound": lower_bound,
            "gap": gap,
            "optimal": optimal,
            "status": status,
            "method": method,
        })
        if grid is not UNSET:
            field_dict["grid"] = grid
        if runtime_s is not UNSET:
            field_dict["runtime_s"] = runtime_s

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        d = dict(src_dict)
        selected_points = cast(list[int], d.pop("selected_points"))


        size = d.pop("size")

        points_total = d.pop("points_total")

        min_points = d.pop("min_points")

        def _parse_objective(data: object) -> float | None:
            if data is None:
                return data
            return cast(float | None, data)

        objective = _parse_objective(d.pop("objective"))


        def _parse_lower_bound(data: object) -> float | None:
            if data is None:
                return data
            return cast(float | None, data)

        lower_bound = _parse_lower_bound(d.pop("lower_bound"))


        def _parse_gap(data: object) -> float | None:
            if data is None:
                return data
            return cast(float | None, data)

        gap = _parse_gap(d.pop("gap"))


        optimal = d.pop("optimal")

        status = d.pop("status")

        method = d.pop("method")

        grid = d.pop("grid", UNSET)

        def _parse_runtime_s(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        runtime_s = _parse_runtime_s(d.pop("runtime_s", UNSET))


        point_statistics = cls(
            selected_points=selected_points,
            size=size,
            points_total=points_total,
            min_points=min_points,
            objective=objective,
            lower_bound=lower_bound,
            gap=gap,
            optimal=optimal,
            status=status,
            method=method,
            grid=grid,
            runtime_s=runtime_s,
        )


        point_statistics.additional_properties = d
        return point_statistics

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
