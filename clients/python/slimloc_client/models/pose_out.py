from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..types import UNSET, Unset
from typing import cast






T = TypeVar("T", bound="PoseOut")



@_attrs_define
class PoseOut:
    """ 
        Attributes:
            qvec (list[float]): cam_from_world rotation, quaternion w, x, y, z.
            tvec (list[float]): cam_from_world translation.
            center (list[float]): Camera centre in world coordinates.
            inliers (int): 2D-3D inliers of the absolute pose (>= 12).
            focal_px (float | None | Unset): Focal length in pixels: EXIF when known, refined or estimated.
     """

    qvec: list[float]
    tvec: list[float]
    center: list[float]
    inliers: int
    focal_px: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        qvec = self.qvec



        tvec = self.tvec



        center = self.center



        inliers = self.inliers

        focal_px: float | None | Unset
        if isinstance(self.focal_px, Unset):
            focal_px = UNSET
        else:
            focal_px = self.focal_px


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "qvec": qvec,
            "tvec": tvec,
            "center": center,
            "inliers": inliers,
        })
        if focal_px is not UNSET:
            field_dict["focal_px"] = focal_px

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        d = dict(src_dict)
        qvec = cast(list[float], d.pop("qvec"))


        tvec = cast(list[float], d.pop("tvec"))


        center = cast(list[float], d.pop("center"))


        inliers = d.pop("inliers")

        def _parse_focal_px(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        focal_px = _parse_focal_px(d.pop("focal_px", UNSET))


        pose_out = cls(
            qvec=qvec,
            tvec=tvec,
            center=center,
            inliers=inliers,
            focal_px=focal_px,
        )


        pose_out.additional_properties = d
        return pose_out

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
