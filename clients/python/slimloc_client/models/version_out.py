from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..models.reduction_kind import ReductionKind
from ..models.reduction_method import ReductionMethod
from typing import cast
import datetime

if TYPE_CHECKING:
  from ..models.reduction_params import ReductionParams
  from ..models.reduction_statistics import ReductionStatistics





T = TypeVar("T", bound="VersionOut")



@_attrs_define
class VersionOut:
    """ The manifest of one published version; published versions never change.

        Attributes:
            name (str): The database.
            version (int): The version number (1, 2, ...).
            dataset_id (None | str): The dataset the version was reduced from.
            job_id (None | str): The reduction job that wrote it.
            kind (ReductionKind): What a reduction selects: images, 3D points, or keyframes and then their points.
            method (ReductionMethod): How: greedy, an ILP solved by HiGHS, or the exact connected dominating set.
            params (ReductionParams): Parameters of the cores; every field is optional and validated here, unknown fields
                are
                rejected.
            statistics (ReductionStatistics): What a reduction did (``app.core.reduce.reduce_database``): sizes before and
                after, the
                proven lower bound and optimality of the last stage, and each stage's own numbers. Every
                reduction writes them all; each may be absent from a version published otherwise.
            created_at (datetime.datetime):
            checksum (str): Checksum of the version's content (every file, by path).
            size_bytes (int): Bytes on disk of the version's directory.
     """

    name: str
    version: int
    dataset_id: None | str
    job_id: None | str
    kind: ReductionKind
    method: ReductionMethod
    params: ReductionParams
    statistics: ReductionStatistics
    created_at: datetime.datetime
    checksum: str
    size_bytes: int
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        from ..models.reduction_params import ReductionParams # noqa: PLC0415
        from ..models.reduction_statistics import ReductionStatistics # noqa: PLC0415
        name = self.name

        version = self.version

        dataset_id: None | str
        dataset_id = self.dataset_id

        job_id: None | str
        job_id = self.job_id

        kind = self.kind.value

        method = self.method.value

        params = self.params.to_dict()

        statistics = self.statistics.to_dict()

        created_at = self.created_at.isoformat()

        checksum = self.checksum

        size_bytes = self.size_bytes


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "name": name,
            "version": version,
            "dataset_id": dataset_id,
            "job_id": job_id,
            "kind": kind,
            "method": method,
            "params": params,
            "statistics": statistics,
            "created_at": created_at,
            "checksum": checksum,
            "size_bytes": size_bytes,
        })

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        from ..models.reduction_params import ReductionParams # noqa: PLC0415
        from ..models.reduction_statistics import ReductionStatistics # noqa: PLC0415
        d = dict(src_dict)
        name = d.pop("name")

        version = d.pop("version")

        def _parse_dataset_id(data: object) -> None | str:
            if data is None:
                return data
            return cast(None | str, data)

        dataset_id = _parse_dataset_id(d.pop("dataset_id"))


        def _parse_job_id(data: object) -> None | str:
            if data is None:
                return data
            return cast(None | str, data)

        job_id = _parse_job_id(d.pop("job_id"))


        kind = ReductionKind(d.pop("kind"))




        method = ReductionMethod(d.pop("method"))




        params = ReductionParams.from_dict(d.pop("params"))




        statistics = ReductionStatistics.from_dict(d.pop("statistics"))




        created_at = datetime.datetime.fromisoformat(d.pop("created_at"))




        checksum = d.pop("checksum")

        size_bytes = d.pop("size_bytes")

        version_out = cls(
            name=name,
            version=version,
            dataset_id=dataset_id,
            job_id=job_id,
            kind=kind,
            method=method,
            params=params,
            statistics=statistics,
            created_at=created_at,
            checksum=checksum,
            size_bytes=size_bytes,
        )


        version_out.additional_properties = d
        return version_out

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
