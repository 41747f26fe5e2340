from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..types import UNSET, Unset
from typing import cast

if TYPE_CHECKING:
  from ..models.localize_timing import LocalizeTiming
  from ..models.match_out import MatchOut
  from ..models.pose_out import PoseOut





T = TypeVar("T", bound="LocalizeOut")



@_attrs_define
class LocalizeOut:
    """ 
        Attributes:
            image (str): The query photo's file name.
            location (None | str): The recognised place, null when none verified.
            match (MatchOut | None): The verified database image of `location`; null when none.
            pose (None | PoseOut): 6-DoF pose when registered (enough inliers).
            timing_ms (LocalizeTiming): Milliseconds per stage of one localization.
            database (str): The database used.
            version (int): Its version used (the latest when none was given).
            reason (None | str | Unset): Why there is no place or no pose, in numbers a user can act on (e.g. `best
                candidate sacre_coeur/0003.jpg: 9 inliers, needs 15`, `pose: 7 2D-3D matches in lund_door, needs 12`, `this
                database has no 3D points`); null when both were found.
     """

    image: str
    location: None | str
    match: MatchOut | None
    pose: None | PoseOut
    timing_ms: LocalizeTiming
    database: str
    version: int
    reason: None | str | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        from ..models.localize_timing import LocalizeTiming # noqa: PLC0415
        from ..models.match_out import MatchOut # noqa: PLC0415
        from ..models.pose_out import PoseOut # noqa: PLC0415
        image = self.image

        location: None | str
        location = self.location

        match: dict[str, Any] | None
        if isinstance(self.match, MatchOut):
            match = self.match.to_dict()
        else:
            match = self.match

        pose: dict[str, Any] | None
        if isinstance(self.pose, PoseOut):
            pose = self.pose.to_dict()
        else:
            pose = self.pose

        timing_ms = self.timing_ms.to_dict()

        database = self.database

        version = self.version

        reason: None | str | Unset
        if isinstance(self.reason, Unset):
            reason = UNSET
        else:
            reason = self.reason


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "image": image,
            "location": location,
            "match": match,
            "pose": pose,
            "timing_ms": timing_ms,
            "database": database,
            "version": version,
        })
        if reason is not UNSET:
            field_dict["reason"] = reason

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        from ..models.localize_timing import LocalizeTiming # noqa: PLC0415
        from ..models.match_out import MatchOut # noqa: PLC0415
        from ..models.pose_out import PoseOut # noqa: PLC0415
        d = dict(src_dict)
        image = d.pop("image")

        def _parse_location(data: object) -> None | str:
            if data is None:
                return data
            return cast(None | str, data)

        location = _parse_location(d.pop("location"))


        def _parse_match(data: object) -> MatchOut | None:
            if data is None:
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                match_type_0 = MatchOut.from_dict(data)



                return match_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(MatchOut | None, data)

        match = _parse_match(d.pop("match"))


        def _parse_pose(data: object) -> None | PoseOut:
            if data is None:
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                pose_type_0 = PoseOut.from_dict(data)



                return pose_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | PoseOut, data)

        pose = _parse_pose(d.pop("pose"))


        timing_ms = LocalizeTiming.from_dict(d.pop("timing_ms"))




        database = d.pop("database")

        version = d.pop("version")

        def _parse_reason(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        reason = _parse_reason(d.pop("reason", UNSET))


        localize_out = cls(
            image=image,
            location=location,
            match=match,
            pose=pose,
            timing_ms=timing_ms,
            database=database,
            version=version,
            reason=reason,
        )


        localize_out.additional_properties = d
        return localize_out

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
