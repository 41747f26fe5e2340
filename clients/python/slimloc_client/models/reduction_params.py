from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar, BinaryIO, TextIO, TYPE_CHECKING, Generator

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

from ..models.graph_kind import GraphKind
from ..models.point_weights import PointWeights
from ..types import UNSET, Unset
from typing import cast






T = TypeVar("T", bound="ReductionParams")



@_attrs_define
class ReductionParams:
    """ Parameters of the cores; every field is optional and validated here, unknown fields are
    rejected.

        Attributes:
            cover_number (int | Unset): Keyframes: every image must be similar to at least this many keyframes (itself
                included), the k of a k-fold dominating set (Havlena et al. Sec. 3.1). Default: 1.
            graph (GraphKind | Unset): The image graph of keyframe selection.
            threshold (float | None | Unset): Keyframes: edge weight at or above which two images are neighbours: a tf-idf
                cosine similarity in [0, 1] for `graph` `tfidf`, a number of shared points for `covisibility`; null (the
                default) takes the 70 % quantile of the within-place edge weights, which kept >= 95 % of the full database's
                recognitions on our benchmark (images left with no neighbour are kept; docs/keyframes.md, 'Default threshold').
            connect (bool | Unset): Keyframes: add connectors so the keyframes form a connected dominating set. Default:
                True.
            min_points (int | Unset): Points: every training image must still see at least this many kept points (b of Park
                et al. Eq. (3)). Default: 20.
            grid (int | None | Unset): Points: spread. Each image is also cut into grid x grid cells, and every cell must
                keep ceil(min_points / grid^2) of the points it sees (all of them when it sees fewer), so the kept points cover
                the whole frame and poses stay accurate. 1 is Park et al.'s problem. null (the default) takes 3, or 1 when
                `cooccurrence` is set (Eq. (4) counts pairs per image and cannot be combined with cells: grid > 1 with a co-
                occurrence weight is refused). docs/pointcover.md, 'Spread'.
            weights (PointWeights | Unset): The cost of a point in point reduction.
            slack (float | None | Unset): Points: lambda of Park et al. Eq. (5), the price of each missing observation; null
                makes the coverage constraints hard.
            cooccurrence (float | Unset): Points: weight W of the co-occurrence term Q of Park et al. Eq. (4). Default: 0.0.
            time_limit (float | Unset): Seconds the solver may run (ILP/exact), at most a day; it then returns its best
                solution and the proven bound. Default: 60.0.
            mip_gap (float | Unset): Relative MIP gap at which the solver stops. Default: 0.0001.
     """

    cover_number: int | Unset = 1
    graph: GraphKind | Unset = UNSET
    threshold: float | None | Unset = UNSET
    connect: bool | Unset = True
    min_points: int | Unset = 20
    grid: int | None | Unset = UNSET
    weights: PointWeights | Unset = UNSET
    slack: float | None | Unset = UNSET
    cooccurrence: float | Unset = 0.0
    time_limit: float | Unset = 60.0
    mip_gap: float | Unset = 0.0001





    def to_dict(self) -> dict[str, Any]:
        cover_number = self.cover_number

        graph: str | Unset = UNSET
        if not isinstance(self.graph, Unset):
            graph = self.graph.value


        threshold: float | None | Unset
        if isinstance(self.threshold, Unset):
            threshold = UNSET
        else:
            threshold = self.threshold

        connect = self.connect

        min_points = self.min_points

        grid: int | None | Unset
        if isinstance(self.grid, Unset):
            grid = UNSET
        else:
            grid = self.grid

        weights: str | Unset = UNSET
        if not isinstance(self.weights, Unset):
            weights = self.weights.value


        slack: float | None | Unset
        if isinstance(self.slack, Unset):
            slack = UNSET
        else:
            slack = self.slack

        cooccurrence = self.cooccurrence

        time_limit = self.time_limit

        mip_gap = self.mip_gap


        field_dict: dict[str, Any] = {}

        field_dict.update({
        })
        if cover_number is not UNSET:
            field_dict["cover_number"] = cover_number
        if graph is not UNSET:
            field_dict["graph"] = graph
        if threshold is not UNSET:
            field_dict["threshold"] = threshold
        if connect is not UNSET:
            field_dict["connect"] = connect
        if min_points is not UNSET:
            field_dict["min_points"] = min_points
        if grid is not UNSET:
            field_dict["grid"] = grid
        if weights is not UNSET:
            field_dict["weights"] = weights
        if slack is not UNSET:
            field_dict["slack"] = slack
        if cooccurrence is not UNSET:
            field_dict["cooccurrence"] = cooccurrence
        if time_limit is not UNSET:
            field_dict["time_limit"] = time_limit
        if mip_gap is not UNSET:
            field_dict["mip_gap"] = mip_gap

        return field_dict



    @classmethod
    def from_dict(cls: type[T], src_dict: Mapping[str, Any]) -> T:
        d = dict(src_dict)
        cover_number = d.pop("cover_number", UNSET)

        _graph = d.pop("graph", UNSET)
        graph: GraphKind | Unset
        if isinstance(_graph,  Unset):
            graph = UNSET
        else:
            graph = GraphKind(_graph)




        def _parse_threshold(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        threshold = _parse_threshold(d.pop("threshold", UNSET))


        connect = d.pop("connect", UNSET)

        min_points = d.pop("min_points", UNSET)

        def _parse_grid(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        grid = _parse_grid(d.pop("grid", UNSET))


        _weights = d.pop("weights", UNSET)
        weights: PointWeights | Unset
        if isinstance(_weights,  Unset):
            weights = UNSET
        else:
            weights = PointWeights(_weights)




        def _parse_slack(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        slack = _parse_slack(d.pop("slack", UNSET))


        cooccurrence = d.pop("cooccurrence", UNSET)

        time_limit = d.pop("time_limit", UNSET)

        mip_gap = d.pop("mip_gap", UNSET)

        reduction_params = cls(
            cover_number=cover_number,
            graph=graph,
            threshold=threshold,
            connect=connect,
            min_points=min_points,
            grid=grid,
            weights=weights,
            slack=slack,
            cooccurrence=cooccurrence,
            time_limit=time_limit,
            mip_gap=mip_gap,
        )

        return reduction_params

