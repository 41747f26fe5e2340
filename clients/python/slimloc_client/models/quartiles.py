from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset







T = TypeVar("T", bound="Quartiles")



@_attrs_define
class Quartiles:
    """ 
        Attributes:
            q1 (float):
            median (float):
            q3 (float):
     """

    q1: float
    median: float
    q3: float
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        q1 = self.q1

        median = self.median

        q3 = self.q3


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "q1": q1,
            "median": median,
            "q3": q3,
        })

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        d = dict(src_dict)
        q1 = d.pop("q1")

        median = d.pop("median")

        q3 = d.pop("q3")

        quartiles = cls(
            q1=q1,
            median=median,
            q3=q3,
        )


        quartiles.additional_properties = d
        return quartiles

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
