from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..models.dataset_out_model_format_type_0 import DatasetOutModelFormatType0
from ..models.job_status import JobStatus
from typing import cast
import datetime

if TYPE_CHECKING:
  from ..models.error_detail import ErrorDetail
  from ..models.place_out import PlaceOut





T = TypeVar("T", bound="DatasetOut")



@_attrs_define
class DatasetOut:
    """ 
        Attributes:
            id (str):
            name (str):
            status (JobStatus): Lifecycle of a job (and of a dataset, whose status is its index job's).
            progress (float): Progress of the index job.
            stage (None | str): Stage of the index job.
            job_id (None | str): The index job (features, vocabulary, tf-idf, graph).
            images (int): Number of photos over all places.
            places (list[PlaceOut]):
            model_format (DatasetOutModelFormatType0 | None): Format of the SfM model that came with the photos, if any.
            points (int | None): 3D points of the indexed model; null without a model or before indexing.
            errors (list[ErrorDetail]): Why indexing failed, when it did.
            created_at (datetime.datetime):
     """

    id: str
    name: str
    status: JobStatus
    progress: float
    stage: None | str
    job_id: None | str
    images: int
    places: list[PlaceOut]
    model_format: DatasetOutModelFormatType0 | None
    points: int | None
    errors: list[ErrorDetail]
    created_at: datetime.datetime
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        from ..models.error_detail import ErrorDetail # noqa: PLC0415
        from ..models.place_out import PlaceOut # noqa: PLC0415
        id = self.id

        name = self.name

        status = self.status.value

        progress = self.progress

        stage: None | str
        stage = self.stage

        job_id: None | str
        job_id = self.job_id

        images = self.images

        places = []
        for places_item_data in self.places:
            places_item = places_item_data.to_dict()
            places.append(places_item)



        model_format: None | str
        if isinstance(self.model_format, DatasetOutModelFormatType0):
            model_format = self.model_format.value
        else:
            model_format = self.model_format

        points: int | None
        points = self.points

        errors = []
        for errors_item_data in self.errors:
            errors_item = errors_item_data.to_dict()
            errors.append(errors_item)



        created_at = self.created_at.isoformat()


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "id": id,
            "name": name,
            "status": status,
            "progress": progress,
            "stage": stage,
            "job_id": job_id,
            "images": images,
            "places": places,
            "model_format": model_format,
            "points": points,
            "errors": errors,
            "created_at": created_at,
        })

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        from ..models.error_detail import ErrorDetail # noqa: PLC0415
        from ..models.place_out import PlaceOut # noqa: PLC0415
        d = dict(src_dict)
        id = d.pop("id")

        name = d.pop("name")

        status = JobStatus(d.pop("status"))




        progress = d.pop("progress")

        def _parse_stage(data: object) -> None | str:
            if data is None:
                return data
            return cast(None | str, data)

        stage = _parse_stage(d.pop("stage"))


        def _parse_job_id(data: object) -> None | str:
            if data is None:
                return data
            return cast(None | str, data)

        job_id = _parse_job_id(d.pop("job_id"))


        images = d.pop("images")

        places = []
        _places = d.pop("places")
        for places_item_data in (_places):
            places_item = PlaceOut.from_dict(places_item_data)



            places.append(places_item)


        def _parse_model_format(data: object) -> DatasetOutModelFormatType0 | None:
            if data is None:
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                model_format_type_0 = DatasetOutModelFormatType0(data)



                return model_format_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(DatasetOutModelFormatType0 | None, data)

        model_format = _parse_model_format(d.pop("model_format"))


        def _parse_points(data: object) -> int | None:
            if data is None:
                return data
            return cast(int | None, data)

        points = _parse_points(d.pop("points"))


        errors = []
        _errors = d.pop("errors")
        for errors_item_data in (_errors):
            errors_item = ErrorDetail.from_dict(errors_item_data)



            errors.append(errors_item)


        created_at = datetime.datetime.fromisoformat(d.pop("created_at"))




        dataset_out = cls(
            id=id,
            name=name,
            status=status,
            progress=progress,
            stage=stage,
            job_id=job_id,
            images=images,
            places=places,
            model_format=model_format,
            points=points,
            errors=errors,
            created_at=created_at,
        )


        dataset_out.additional_properties = d
        return dataset_out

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
