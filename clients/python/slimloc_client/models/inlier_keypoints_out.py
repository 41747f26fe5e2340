from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from typing import cast






T = TypeVar("T", bound="InlierKeypointsOut")



@_attrs_define
class InlierKeypointsOut:
    """ 
        Attributes:
            query (list[list[float]]): (I, 2) x, y in the query photo's pixels.
            database (list[list[float]]): (I, 2) x, y of the same inliers in the database photo's pixels.
            query_size (list[int]): Width, height of the query photo.
            database_size (list[int]): Width, height of the database photo.
     """

    query: list[list[float]]
    database: list[list[float]]
    query_size: list[int]
    database_size: list[int]
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        query = []
        for query_item_data in self.query:
            query_item = query_item_data


            query.append(query_item)



        database = []
        for database_item_data in self.database:
            database_item = database_item_data


            database.append(database_item)



        query_size = self.query_size



        database_size = self.database_size




        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "query": query,
            "database": database,
            "query_size": query_size,
            "database_size": database_size,
        })

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        d = dict(src_dict)
        query = []
        _query = d.pop("query")
        for query_item_data in (_query):
            query_item = cast(list[float], query_item_data)

            query.append(query_item)


        database = []
        _database = d.pop("database")
        for database_item_data in (_database):
            database_item = cast(list[float], database_item_data)

            database.append(database_item)


        query_size = cast(list[int], d.pop("query_size"))


        database_size = cast(list[int], d.pop("database_size"))


        inlier_keypoints_out = cls(
            query=query,
            database=database,
            query_size=query_size,
            database_size=database_size,
        )


        inlier_keypoints_out.additional_properties = d
        return inlier_keypoints_out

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
