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
  from ..models.reduction_params import ReductionParams





T = TypeVar("T", bound="ReductionCreate")



@_attrs_define
class ReductionCreate:
    """ 
        Attributes:
            dataset_id (str): An indexed dataset (`status` `succeeded`).
            database (str): Lower-case letters, digits, `.`, `_` and `-`; 1-64 characters, starting with a letter or digit.
            kind (ReductionKind): What a reduction selects: images, 3D points, or keyframes and then their points.
            method (ReductionMethod | Unset): How: greedy, an ILP solved by HiGHS, or the exact connected dominating set.
            params (ReductionParams | Unset): Parameters of the cores; every field is optional and validated here, unknown
                fields are
                rejected.
     """

    dataset_id: str
    database: str
    kind: ReductionKind
    method: ReductionMethod | Unset = UNSET
    params: ReductionParams | Unset = UNSET





    def to_dict(self) -> dict[str, Any]:
        from ..models.reduction_params import ReductionParams # noqa: PLC0415
        dataset_id = self.dataset_id

        database = self.database

        kind = self.kind.value

        method: str | Unset = UNSET
        if not isinstance(self.method, Unset):
            method = self.method.value


        params: dict[str, Any] | Unset = UNSET
        if not isinstance(self.params, Unset):
            params = self.params.to_dict()


        field_dict: dict[str, Any] = {}

        field_dict.update({
            "dataset_id": dataset_id,
            "database": database,
            "kind": kind,
        })
        if method is not UNSET:
            field_dict["method"] = method
        if params is not UNSET:
            field_dict["params"] = params

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        from ..models.reduction_params import ReductionParams # noqa: PLC0415
        d = dict(src_dict)
        dataset_id = d.pop("dataset_id")

        database = d.pop("database")

        kind = ReductionKind(d.pop("kind"))




        _method = d.pop("method", UNSET)
        method: ReductionMethod | Unset
        if isinstance(_method,  Unset):
            method = UNSET
        else:
            method = ReductionMethod(_method)




        _params = d.pop("params", UNSET)
        params: ReductionParams | Unset
        if isinstance(_params,  Unset):
            params = UNSET
        else:
            params = ReductionParams.from_dict(_params)




        reduction_create = cls(
            dataset_id=dataset_id,
            database=database,
            kind=kind,
            method=method,
            params=params,
        )

        return reduction_create

