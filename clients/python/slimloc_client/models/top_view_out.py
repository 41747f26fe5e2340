from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from typing import cast

if TYPE_CHECKING:
  from ..models.top_view_camera import TopViewCamera





T = TypeVar("T", bound="TopViewOut")



@_attrs_define
class TopViewOut:
    """ One place of a version seen from above, as data to draw (with a localized camera).

        Attributes:
            database (str):
            version (int):
            place (str): The place drawn.
            units (str): Units of every position (an SfM model has no metric scale).
            basis (list[list[float]]): (2, 3): a world point X (e.g. a pose's `center`) is at `basis @ X`.
            points_total (int): The place's 3D points in this version.
            points (list[list[float]]): (P, 2) ground-plane positions of at most 4000 of them (a random sample).
            cameras (list[TopViewCamera]): The place's database cameras.
            bounds (list[list[float]]): [[u_min, v_min], [u_max, v_max]]: the points' 1-99 % box with the cameras.
     """

    database: str
    version: int
    place: str
    units: str
    basis: list[list[float]]
    points_total: int
    points: list[list[float]]
    cameras: list[TopViewCamera]
    bounds: list[list[float]]
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        from ..models.top_view_camera import TopViewCamera # noqa: PLC0415
        database = self.database

        version = self.version

        place = self.place

        units = self.units

        basis = []
        for basis_item_data in self.basis:
            basis_item = basis_item_data


            basis.append(basis_item)



        points_total = self.points_total

        points = []
        for points_item_data in self.points:
            points_item = points_item_data


            points.append(points_item)



        cameras = []
        for cameras_item_data in self.cameras:
            cameras_item = cameras_item_data.to_dict()
            cameras.append(cameras_item)



        bounds = []
        for bounds_item_data in self.bounds:
            bounds_item = bounds_item_data


            bounds.append(bounds_item)




        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "database": database,
            "version": version,
            "place": place,
            "units": units,
            "basis": basis,
            "points_total": points_total,
            "points": points,
            "cameras": cameras,
            "bounds": bounds,
        })

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        from ..models.top_view_camera import TopViewCamera # noqa: PLC0415
        d = dict(src_dict)
        database = d.pop("database")

        version = d.pop("version")

        place = d.pop("place")

        units = d.pop("units")

        basis = []
        _basis = d.pop("basis")
        for basis_item_data in (_basis):
            basis_item = cast(list[float], basis_item_data)

            basis.append(basis_item)


        points_total = d.pop("points_total")

        points = []
        _points = d.pop("points")
        for points_item_data in (_points):
            points_item = cast(list[float], points_item_data)

            points.append(points_item)


        cameras = []
        _cameras = d.pop("cameras")
        for cameras_item_data in (_cameras):
            cameras_item = TopViewCamera.from_dict(cameras_item_data)



            cameras.append(cameras_item)


        bounds = []
        _bounds = d.pop("bounds")
        for bounds_item_data in (_bounds):
            bounds_item = cast(list[float], bounds_item_data)

            bounds.append(bounds_item)


        top_view_out = cls(
            database=database,
            version=version,
            place=place,
            units=units,
            basis=basis,
            points_total=points_total,
            points=points,
            cameras=cameras,
            bounds=bounds,
        )


        top_view_out.additional_properties = d
        return top_view_out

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
