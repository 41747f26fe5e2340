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






T = TypeVar("T", bound="BodyCreateDataset")



@_attrs_define
class BodyCreateDataset:
    """ 
        Attributes:
            archive (File): A zip or tar (.tar, .tar.gz, .tar.bz2, .tar.xz) of one folder per place with its photos;
                optionally a COLMAP model folder (cameras, images, points3D as .bin or .txt, with its database.db), a Bundler
                bundle.out with its image list, or an .nvm file.
            name (str): A name for people.
            vocab_size (int | None | Unset): Visual words of the vocabulary (default 10000).
            max_features (int | None | Unset): SIFT features per photo at most (default 4096).
            max_size (int | None | Unset): Long side photos are resized to (default 1024).
     """

    archive: File
    name: str
    vocab_size: int | None | Unset = UNSET
    max_features: int | None | Unset = UNSET
    max_size: int | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        archive = self.archive.to_tuple()


        name = self.name

        vocab_size: int | None | Unset
        if isinstance(self.vocab_size, Unset):
            vocab_size = UNSET
        else:
            vocab_size = self.vocab_size

        max_features: int | None | Unset
        if isinstance(self.max_features, Unset):
            max_features = UNSET
        else:
            max_features = self.max_features

        max_size: int | None | Unset
        if isinstance(self.max_size, Unset):
            max_size = UNSET
        else:
            max_size = self.max_size


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "archive": archive,
            "name": name,
        })
        if vocab_size is not UNSET:
            field_dict["vocab_size"] = vocab_size
        if max_features is not UNSET:
            field_dict["max_features"] = max_features
        if max_size is not UNSET:
            field_dict["max_size"] = max_size

        return field_dict


    def to_multipart(self) -> types.RequestFiles:
        files: types.RequestFiles = []

        files.append(("archive", self.archive.to_tuple()))



        files.append(("name", (None, str(self.name).encode(), "text/plain")))



        if not isinstance(self.vocab_size, Unset):
            if isinstance(self.vocab_size, int):

                files.append(("vocab_size", (None, str(self.vocab_size).encode(), "text/plain")))
            else:
                files.append(("vocab_size", (None, str(self.vocab_size).encode(), "text/plain")))


        if not isinstance(self.max_features, Unset):
            if isinstance(self.max_features, int):

                files.append(("max_features", (None, str(self.max_features).encode(), "text/plain")))
            else:
                files.append(("max_features", (None, str(self.max_features).encode(), "text/plain")))


        if not isinstance(self.max_size, Unset):
            if isinstance(self.max_size, int):

                files.append(("max_size", (None, str(self.max_size).encode(), "text/plain")))
            else:
                files.append(("max_size", (None, str(self.max_size).encode(), "text/plain")))



        for prop_name, prop in self.additional_properties.items():
            files.append((prop_name, (None, str(prop).encode(), "text/plain")))



        return files


    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        d = dict(src_dict)
        archive = File(
             payload = BytesIO(d.pop("archive"))
        )




        name = d.pop("name")

        def _parse_vocab_size(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        vocab_size = _parse_vocab_size(d.pop("vocab_size", UNSET))


        def _parse_max_features(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        max_features = _parse_max_features(d.pop("max_features", UNSET))


        def _parse_max_size(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        max_size = _parse_max_size(d.pop("max_size", UNSET))


        body_create_dataset = cls(
            archive=archive,
            name=name,
            vocab_size=vocab_size,
            max_features=max_features,
            max_size=max_size,
        )


        body_create_dataset.additional_properties = d
        return body_create_dataset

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
