from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field
import json
from .. import types

from ..types import UNSET, Unset

from ..models.body_localize_verification import BodyLocalizeVerification
from ..types import File, FileTypes
from ..types import UNSET, Unset
from io import BytesIO
from typing import cast






T = TypeVar("T", bound="BodyLocalize")



@_attrs_define
class BodyLocalize:
    """ 
        Attributes:
            image (File): The query photo (JPEG, PNG, ...).
            database (str): The database name.
            version (int | None | Unset): The version; the latest when omitted.
            verification (BodyLocalizeVerification | Unset): `default`: fundamental matrix (MAGSAC++), a place needs >= 15
                inliers and 1.5x the best other place's; `paper`: Havlena et al.'s homography rule (4 px, >= 100 inliers, ratio
                > 10 %). See docs/localization.md. Default: BodyLocalizeVerification.DEFAULT.
            inlier_keypoints (bool | Unset): Add `match.inlier_keypoints`: the verified keypoint pairs in both photos'
                pixels, for drawing the matches. Default: False.
     """

    image: File
    database: str
    version: int | None | Unset = UNSET
    verification: BodyLocalizeVerification | Unset = BodyLocalizeVerification.DEFAULT
    inlier_keypoints: bool | Unset = False
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        image = self.image.to_tuple()


        database = self.database

        version: int | None | Unset
        if isinstance(self.version, Unset):
            version = UNSET
        else:
            version = self.version

        verification: str | Unset = UNSET
        if not isinstance(self.verification, Unset):
            verification = self.verification.value


        inlier_keypoints = self.inlier_keypoints


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "image": image,
            "database": database,
        })
        if version is not UNSET:
            field_dict["version"] = version
        if verification is not UNSET:
            field_dict["verification"] = verification
        if inlier_keypoints is not UNSET:
            field_dict["inlier_keypoints"] = inlier_keypoints

        return field_dict


    def to_multipart(self) -> types.RequestFiles:
        files: types.RequestFiles = []

        files.append(("image", self.image.to_tuple()))



        files.append(("database", (None, str(self.database).encode(), "text/plain")))



        if not isinstance(self.version, Unset):
            if isinstance(self.version, int):

                files.append(("version", (None, str(self.version).encode(), "text/plain")))
            else:
                files.append(("version", (None, str(self.version).encode(), "text/plain")))


        if not isinstance(self.verification, Unset):
            files.append(("verification",  (None, str(self.verification.value).encode(), "text/plain")))



        if not isinstance(self.inlier_keypoints, Unset):
            files.append(("inlier_keypoints", (None, str(self.inlier_keypoints).encode(), "text/plain")))




        for prop_name, prop in self.additional_properties.items():
            files.append((prop_name, (None, str(prop).encode(), "text/plain")))



        return files


    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        d = dict(src_dict)
        image = File(
             payload = BytesIO(d.pop("image"))
        )




        database = d.pop("database")

        def _parse_version(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        version = _parse_version(d.pop("version", UNSET))


        _verification = d.pop("verification", UNSET)
        verification: BodyLocalizeVerification | Unset
        if isinstance(_verification,  Unset):
            verification = UNSET
        else:
            verification = BodyLocalizeVerification(_verification)




        inlier_keypoints = d.pop("inlier_keypoints", UNSET)

        body_localize = cls(
            image=image,
            database=database,
            version=version,
            verification=verification,
            inlier_keypoints=inlier_keypoints,
        )


        body_localize.additional_properties = d
        return body_localize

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
