from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..types import UNSET, Unset
from typing import cast






T = TypeVar("T", bound="DatabaseStats")



@_attrs_define
class DatabaseStats:
    """ The size of a localization database (``LocalizationDatabase.stats()``).

        Attributes:
            images (int): Database images.
            points (int): 3D points of its model (0 without one).
            bytes_ (int): Bytes on disk of the database's directory.
            observations (int | None | Unset): 2D-3D observations.
            features (int | None | Unset): Stored keypoints.
            places (list[str] | Unset): Its places.
            vocabulary_size (int | None | Unset): Visual words.
     """

    images: int
    points: int
    bytes_: int
    observations: int | None | Unset = UNSET
    features: int | None | Unset = UNSET
    places: list[str] | Unset = UNSET
    vocabulary_size: int | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        images = self.images

        points = self.points

        bytes_ = self.bytes_

        observations: int | None | Unset
        if isinstance(self.observations, Unset):
            observations = UNSET
        else:
            observations = self.observations

        features: int | None | Unset
        if isinstance(self.features, Unset):
            features = UNSET
        else:
            features = self.features

        places: list[str] | Unset = UNSET
        if not isinstance(self.places, Unset):
            places = self.places



        vocabulary_size: int | None | Unset
        if isinstance(self.vocabulary_size, Unset):
            vocabulary_size = UNSET
        else:
            vocabulary_size = self.vocabulary_size


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "images": images,
            "points": points,
            "bytes": bytes_,
        })
        if observations is not UNSET:
            field_dict["observations"] = observations
        if features is not UNSET:
            field_dict["features"] = features
        if places is not UNSET:
            field_dict["places"] = places
        if vocabulary_size is not UNSET:
            field_dict["vocabulary_size"] = vocabulary_size

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        d = dict(src_dict)
        images = d.pop("images")

        points = d.pop("points")

        bytes_ = d.pop("bytes")

        def _parse_observations(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        observations = _parse_observations(d.pop("observations", UNSET))


        def _parse_features(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        features = _parse_features(d.pop("features", UNSET))


        places = cast(list[str], d.pop("places", UNSET))


        def _parse_vocabulary_size(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        vocabulary_size = _parse_vocabulary_size(d.pop("vocabulary_size", UNSET))


        database_stats = cls(
            images=images,
            points=points,
            bytes_=bytes_,
            observations=observations,
            features=features,
            places=places,
            vocabulary_size=vocabulary_size,
        )


        database_stats.additional_properties = d
        return database_stats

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
