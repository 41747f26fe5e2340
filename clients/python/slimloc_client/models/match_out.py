from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..types import UNSET, Unset
from typing import cast

if TYPE_CHECKING:
  from ..models.inlier_keypoints_out import InlierKeypointsOut
  from ..models.runner_up_out import RunnerUpOut





T = TypeVar("T", bound="MatchOut")



@_attrs_define
class MatchOut:
    """ 
        Attributes:
            image (str): The best verified database image (its photo: `GET
                /databases/{name}/versions/{version}/images/{image}`).
            score (float): Its tf-idf retrieval score.
            inliers (int): Two-view inliers: fundamental matrix (MAGSAC++, 1.5 px at the working resolution) by default,
                homography (4 px) with the paper's rule.
            inlier_ratio (float): Inliers / tentative matches.
            runner_up (None | RunnerUpOut | Unset): The best other place among the verified candidates and its inliers (the
                default rule needs 1.5x these); null when no other place had any.
            inlier_keypoints (InlierKeypointsOut | None | Unset): Only when asked for (`inlier_keypoints=true`): at most 300
                of the two-view inliers, evenly spaced.
     """

    image: str
    score: float
    inliers: int
    inlier_ratio: float
    runner_up: None | RunnerUpOut | Unset = UNSET
    inlier_keypoints: InlierKeypointsOut | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)





    def to_dict(self) -> dict[str, Any]:
        from ..models.inlier_keypoints_out import InlierKeypointsOut # noqa: PLC0415
        from ..models.runner_up_out import RunnerUpOut # noqa: PLC0415
        image = self.image

        score = self.score

        inliers = self.inliers

        inlier_ratio = self.inlier_ratio

        runner_up: dict[str, Any] | None | Unset
        if isinstance(self.runner_up, Unset):
            runner_up = UNSET
        elif isinstance(self.runner_up, RunnerUpOut):
            runner_up = self.runner_up.to_dict()
        else:
            runner_up = self.runner_up

        inlier_keypoints: dict[str, Any] | None | Unset
        if isinstance(self.inlier_keypoints, Unset):
            inlier_keypoints = UNSET
        elif isinstance(self.inlier_keypoints, InlierKeypointsOut):
            inlier_keypoints = self.inlier_keypoints.to_dict()
        else:
            inlier_keypoints = self.inlier_keypoints


        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update({
            "image": image,
            "score": score,
            "inliers": inliers,
            "inlier_ratio": inlier_ratio,
        })
        if runner_up is not UNSET:
            field_dict["runner_up"] = runner_up
        if inlier_keypoints is not UNSET:
            field_dict["inlier_keypoints"] = inlier_keypoints

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        from ..models.inlier_keypoints_out import InlierKeypointsOut # noqa: PLC0415
        from ..models.runner_up_out import RunnerUpOut # noqa: PLC0415
        d = dict(src_dict)
        image = d.pop("image")

        score = d.pop("score")

        inliers = d.pop("inliers")

        inlier_ratio = d.pop("inlier_ratio")

        def _parse_runner_up(data: object) -> None | RunnerUpOut | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                runner_up_type_0 = RunnerUpOut.from_dict(data)



                return runner_up_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | RunnerUpOut | Unset, data)

        runner_up = _parse_runner_up(d.pop("runner_up", UNSET))


        def _parse_inlier_keypoints(data: object) -> InlierKeypointsOut | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                inlier_keypoints_type_0 = InlierKeypointsOut.from_dict(data)



                return inlier_keypoints_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(InlierKeypointsOut | None | Unset, data)

        inlier_keypoints = _parse_inlier_keypoints(d.pop("inlier_keypoints", UNSET))


        match_out = cls(
            image=image,
            score=score,
            inliers=inliers,
            inlier_ratio=inlier_ratio,
            runner_up=runner_up,
            inlier_keypoints=inlier_keypoints,
        )


        match_out.additional_properties = d
        return match_out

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
