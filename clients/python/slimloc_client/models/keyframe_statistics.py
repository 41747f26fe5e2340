from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..types import UNSET, Unset
from typing import cast






T = TypeVar("T", bound="KeyframeStatistics")



@_attrs_define
class KeyframeStatistics:
    """ The keyframe stage (``slimloc reduce-images``' JSON, Havlena et al. Sec. 3): the selected
    images and the solver's certificate. More fields (components, connectors, timings) may
    follow.

        Attributes:
            selected (list[str]): The keyframes: dominating set and connectors.
            size (int): Number of keyframes.
            lower_bound (float | None): Proven lower bound on the minimum (connected) dominating set.
            gap (float | None): `(size - lower_bound) / size`.
            optimal (bool): Whether `size` is proven minimal.
            status (str): The solver's status, e.g. `optimal`, `time_limit`.
            method (str): The method that ran.
            kept_images (int | None | Unset): Images kept: the keyframes and the uncoverable ones.
            threshold (float | None | Unset): The edge threshold used.
            runtime_s (float | None | Unset):
     """

    selected: list[str]
    size: int
    lower_bound: float | None
    gap: float | None
    optimal: bool
    status: str
    method: str
    kept_images: int | None | Unset = UNSET
    threshold: float | None | Unset = UNSET
    runtime_s: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        selected = self.selected



        size = self.size

        lower_bound: float | None
        lower_bound = self.lower_bound

        gap: float | None
        gap = self.gap

        optimal = self.optimal

        status = self.status

        method = self.method

        kept_images: int | None | Unset
        if isinstance(self.kept_images, Unset):
            kept_images = UNSET
        else:
            kept_images = self.kept_images

        threshold: float | None | Unset
        if isinstance(self.threshold, Unset):
            threshold = UNSET
        else:
            threshold = self.threshold

        runtime_s: float | None | Unset
        if isinstance(self.runtime_s, Unset):
            runtime_s = UNSET
        else:
            runtime_s = self.runtime_s


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "selected": selected,
            "size": size,
            "lower_bound": lower_bound,
            "gap": gap,
            "optimal": optimal,
            "status": status,
            "method": method,
        })
        if kept_images is not UNSET:
            field_dict["kept_images"] = kept_images
        if threshold is not UNSET:
            field_dict["threshold"] = threshold
        if runtime_s is not UNSET:
            field_dict["runtime_s"] = runtime_s

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        d = dict(src_dict)
        selected = cast(list[str], d.pop("selected"))


        size = d.pop("size")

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

        def _parse_kept_images(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        kept_images = _parse_kept_images(d.pop("kept_images", UNSET))


        def _parse_threshold(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        threshold = _parse_threshold(d.pop("threshold", UNSET))


        def _parse_runtime_s(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        runtime_s = _parse_runtime_s(d.pop("runtime_s", UNSET))


        keyframe_statistics = cls(
            selected=selected,
            size=size,
            lower_bound=lower_bound,
            gap=gap,
            optimal=optimal,
            status=status,
            method=method,
            kept_images=kept_images,
            threshold=threshold,
            runtime_s=runtime_s,
        )


        keyframe_statistics.additional_properties = d
        return keyframe_statistics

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
