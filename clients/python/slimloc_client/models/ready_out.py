from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..models.ready_out_status import ReadyOutStatus
from typing import cast

if TYPE_CHECKING:
  from ..models.ready_out_checks import ReadyOutChecks





T = TypeVar("T", bound="ReadyOut")



@_attrs_define
class ReadyOut:
    """ 
        Attributes:
            status (ReadyOutStatus):
            checks (ReadyOutChecks): `database`, `queue` and `storage`.
     """

    status: ReadyOutStatus
    checks: ReadyOutChecks
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        from ..models.ready_out_checks import ReadyOutChecks # noqa: PLC0415
        status = self.status.value

        checks = self.checks.to_dict()


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "status": status,
            "checks": checks,
        })

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        from ..models.ready_out_checks import ReadyOutChecks # noqa: PLC0415
        d = dict(src_dict)
        status = ReadyOutStatus(d.pop("status"))




        checks = ReadyOutChecks.from_dict(d.pop("checks"))




        ready_out = cls(
            status=status,
            checks=checks,
        )


        ready_out.additional_properties = d
        return ready_out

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
