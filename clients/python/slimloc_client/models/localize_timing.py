from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..types import UNSET, Unset
from typing import cast






T = TypeVar("T", bound="LocalizeTiming")



@_attrs_define
class LocalizeTiming:
    """ Milliseconds per stage of one localization.

        Attributes:
            retrieval (float): Visual words and tf-idf scores.
            verification (float): Two-view verification of the candidates.
            pose (float): The 6-DoF pose: 2D-3D matching and absolute pose.
            total (float): The whole query.
            features (float | None | Unset): SIFT extraction.
     """

    retrieval: float
    verification: float
    pose: float
    total: float
    features: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        retrieval = self.retrieval

        verification = self.verification

        pose = self.pose

        total = self.total

        features: float | None | Unset
        if isinstance(self.features, Unset):
            features = UNSET
        else:
            features = self.features


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "retrieval": retrieval,
            "verification": verification,
            "pose": pose,
            "total": total,
        })
        if features is not UNSET:
            field_dict["features"] = features

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        d = dict(src_dict)
        retrieval = d.pop("retrieval")

        verification = d.pop("verification")

        pose = d.pop("pose")

        total = d.pop("total")

        def _parse_features(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        features = _parse_features(d.pop("features", UNSET))


        localize_timing = cls(
            retrieval=retrieval,
            verification=verification,
            pose=pose,
            total=total,
            features=features,
        )


        localize_timing.additional_properties = d
        return localize_timing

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
