from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field
import json
from .. import types

from ..types import UNSET, Unset

from ..types import File, FileTypes
from ..types import UNSET, Unset
from io import BytesIO
from typing import cast






T = TypeVar("T", bound="BodyCreateEvaluation")



@_attrs_define
class BodyCreateEvaluation:
    """ 
        Attributes:
            archive (File): A zip or tar of query photos in one folder per place (the folder name is the place each photo
                should be recognized as); optionally a COLMAP, Bundler or NVM model whose images include the queries (and
                database images, by name): the ground truth for pose errors.
            versions (list[str]): Versions to evaluate, `NAME:VERSION` (or `NAME` for the latest); repeat the field or
                separate by commas to compare several.
            min_registered_inliers (int | Unset): Pose inliers for a query to count as registered. Default: 12.
     """

    archive: File
    versions: list[str]
    min_registered_inliers: int | Unset = 12
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        archive = self.archive.to_tuple()


        versions = self.versions



        min_registered_inliers = self.min_registered_inliers


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "archive": archive,
            "versions": versions,
        })
        if min_registered_inliers is not UNSET:
            field_dict["min_registered_inliers"] = min_registered_inliers

        return field_dict


    def to_multipart(self) -> types.RequestFiles:
        files: types.RequestFiles = []

        files.append(("archive", self.archive.to_tuple()))



        for versions_item_element in self.versions:
            files.append(("versions", (None, str(versions_item_element).encode(), "text/plain")))




        if not isinstance(self.min_registered_inliers, Unset):
            files.append(("min_registered_inliers", (None, str(self.min_registered_inliers).encode(), "text/plain")))




        for prop_name, prop in self.additional_properties.items():
            files.append((prop_name, (None, str(prop).encode(), "text/plain")))



        return files


    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        d = dict(src_dict)
        archive = File(
             payload = BytesIO(d.pop("archive"))
        )




        versions = cast(list[str], d.pop("versions"))


        min_registered_inliers = d.pop("min_registered_inliers", UNSET)

        body_create_evaluation = cls(
            archive=archive,
            versions=versions,
            min_registered_inliers=min_registered_inliers,
        )


        body_create_evaluation.additional_properties = d
        return body_create_evaluation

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
