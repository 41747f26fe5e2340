from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..models.job_status import JobStatus
from ..models.reduction_kind import ReductionKind
from ..models.reduction_method import ReductionMethod
from ..types import UNSET, Unset
from typing import cast
import datetime

if TYPE_CHECKING:
  from ..models.error_detail import ErrorDetail
  from ..models.reduction_params import ReductionParams
  from ..models.reduction_result import ReductionResult





T = TypeVar("T", bound="ReductionOut")



@_attrs_define
class ReductionOut:
    """ A reduction job. The job row in SQL is the truth: this is a snapshot of it.

        Attributes:
            id (str):
            status (JobStatus): Lifecycle of a job (and of a dataset, whose status is its index job's).
            progress (float):
            stage (None | str): What the job is doing now (the core's stage name).
            attempts (int): How many times a worker started this job.
            cancel_requested (bool):
            dataset_id (None | str):
            database (str):
            kind (ReductionKind): What a reduction selects: images, 3D points, or keyframes and then their points.
            method (ReductionMethod): How: greedy, an ILP solved by HiGHS, or the exact connected dominating set.
            params (ReductionParams): Parameters of the cores; every field is optional and validated here, unknown fields
                are
                rejected.
            result (None | ReductionResult): Set when `status` is `succeeded`.
            error (ErrorDetail | None): Why the job failed (or was cancelled), in the shape of an API error.
            created_at (datetime.datetime):
            started_at (datetime.datetime | None | Unset):
            finished_at (datetime.datetime | None | Unset):
     """

    id: str
    status: JobStatus
    progress: float
    stage: None | str
    attempts: int
    cancel_requested: bool
    dataset_id: None | str
    database: str
    kind: ReductionKind
    method: ReductionMethod
    params: ReductionParams
    result: None | ReductionResult
    error: ErrorDetail | None
    created_at: datetime.datetime
    started_at: datetime.datetime | None | Unset = UNSET
    finished_at: datetime.datetime | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        from ..models.error_detail import ErrorDetail # noqa: PLC0415
        from ..models.reduction_params import ReductionParams # noqa: PLC0415
        from ..models.reduction_result import ReductionResult # noqa: PLC0415
        id = self.id

        status = self.status.value

        progress = self.progress

        stage: None | str
        stage = self.stage

        attempts = self.attempts

        cancel_requested = self.cancel_requested

        dataset_id: None | str
        dataset_id = self.dataset_id

        database = self.database

        kind = self.kind.value

        method = self.method.value

        params = self.params.to_dict()

        result: dict[str, Any] | None
        if isinstance(self.result, ReductionResult):
            result = self.result.to_dict()
        else:
            result = self.result

        error: dict[str, Any] | None
        if isinstance(self.error, ErrorDetail):
            error = self.error.to_dict()
        else:
            error = self.error

        created_at = self.created_at.isoformat()

        started_at: None | str | Unset
        if isinstance(self.started_at, Unset):
            started_at = UNSET
        elif isinstance(self.started_at, datetime.datetime):
            started_at = self.started_at.isoformat()
        else:
            started_at = self.started_at

        finished_at: None | str | Unset
        if isinstance(self.finished_at, Unset):
            finished_at = UNSET
        elif isinstance(self.finished_at, datetime.datetime):
            finished_at = self.finished_at.isoformat()
        else:
            finished_at = self.finished_at


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "id": id,
            "status": status,
            "progress": progress,
            "stage": stage,
            "attempts": attempts,
            "cancel_requested": cancel_requested,
            "dataset_id": dataset_id,
            "database": database,
            "kind": kind,
            "method": method,
            "params": params,
            "result": result,
            "error": error,
            "created_at": created_at,
        })
        if started_at is not UNSET:
            field_dict["started_at"] = started_at
        if finished_at is not UNSET:
            field_dict["finished_at"] = finished_at

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        from ..models.error_detail import ErrorDetail # noqa: PLC0415
        from ..models.reduction_params import ReductionParams # noqa: PLC0415
        from ..models.reduction_result import ReductionResult # noqa: PLC0415
        d = dict(src_dict)
        id = d.pop("id")

        status = JobStatus(d.pop("status"))




        progress = d.pop("progress")

        def _parse_stage(data: object) -> None | str:
            if data is None:
                return data
            return cast(None | str, data)

        stage = _parse_stage(d.pop("stage"))


        attempts = d.pop("attempts")

        cancel_requested = d.pop("cancel_requested")

        def _parse_dataset_id(data: object) -> None | str:
            if data is None:
                return data
            return cast(None | str, data)

        dataset_id = _parse_dataset_id(d.pop("dataset_id"))


        database = d.pop("database")

        kind = ReductionKind(d.pop("kind"))




        method = ReductionMethod(d.pop("method"))




        params = ReductionParams.from_dict(d.pop("params"))




        def _parse_result(data: object) -> None | ReductionResult:
            if data is None:
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                result_type_0 = ReductionResult.from_dict(data)



                return result_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | ReductionResult, data)

        result = _parse_result(d.pop("result"))


        def _parse_error(data: object) -> ErrorDetail | None:
            if data is None:
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                error_type_0 = ErrorDetail.from_dict(data)



                return error_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(ErrorDetail | None, data)

        error = _parse_error(d.pop("error"))


        created_at = datetime.datetime.fromisoformat(d.pop("created_at"))




        def _parse_started_at(data: object) -> datetime.datetime | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                started_at_type_0 = datetime.datetime.fromisoformat(data)



                return started_at_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(datetime.datetime | None | Unset, data)

        started_at = _parse_started_at(d.pop("started_at", UNSET))


        def _parse_finished_at(data: object) -> datetime.datetime | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                finished_at_type_0 = datetime.datetime.fromisoformat(data)



                return finished_at_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(datetime.datetime | None | Unset, data)

        finished_at = _parse_finished_at(d.pop("finished_at", UNSET))


        reduction_out = cls(
            id=id,
            status=status,
            progress=progress,
            stage=stage,
            attempts=attempts,
            cancel_requested=cancel_requested,
            dataset_id=dataset_id,
            database=database,
            kind=kind,
            method=method,
            params=params,
            result=result,
            error=error,
            created_at=created_at,
            started_at=started_at,
            finished_at=finished_at,
        )


        reduction_out.additional_properties = d
        return reduction_out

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
