from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..types import UNSET, Unset
from typing import cast

if TYPE_CHECKING:
  from ..models.reduction_statistics import ReductionStatistics





T = TypeVar("T", bound="ReductionResult")



@_attrs_define
class ReductionResult:
    """ 
        Attributes:
            database (str): The database the version was published into.
            version (int): The version published.
            statistics (ReductionStatistics): What a reduction did (``app.core.reduce.reduce_database``): sizes before and
                after, the
                proven lower bound and optimality of the last stage, and each stage's own numbers. Every
                reduction writes them all; each may be absent from a version published otherwise.
            checksum (None | str | Unset): Content checksum of the version.
            size_bytes (int | None | Unset): Bytes on disk.
     """

    database: str
    version: int
    statistics: ReductionStatistics
    checksum: None | str | Unset = UNSET
    size_bytes: int | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        from ..models.reduction_statistics import ReductionStatistics # noqa: PLC0415
        database = self.database

        version = self.version

        statistics = self.statistics.to_dict()

        checksum: None | str | Unset
        if isinstance(self.checksum, Unset):
            checksum = UNSET
        else:
            checksum = self.checksum

        size_bytes: int | None | Unset
        if isinstance(self.size_bytes, Unset):
            size_bytes = UNSET
        else:
            size_bytes = self.size_bytes


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "database": database,
            "version": version,
            "statistics": statistics,
        })
        if checksum is not UNSET:
            field_dict["checksum"] = checksum
        if size_bytes is not UNSET:
            field_dict["size_bytes"] = size_bytes

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        from ..models.reduction_statistics import ReductionStatistics # noqa: PLC0415
        d = dict(src_dict)
        database = d.pop("database")

        version = d.pop("version")

        statistics = ReductionStatistics.from_dict(d.pop("statistics"))




        def _parse_checksum(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        checksum = _parse_checksum(d.pop("checksum", UNSET))


        def _parse_size_bytes(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        size_bytes = _parse_size_bytes(d.pop("size_bytes", UNSET))


        reduction_result = cls(
            database=database,
            version=version,
            statistics=statistics,
            checksum=checksum,
            size_bytes=size_bytes,
        )


        reduction_result.additional_properties = d
        return reduction_result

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
