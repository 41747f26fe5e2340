""" Contains all the data models used in inputs/outputs """

from .body_create_dataset import BodyCreateDataset
from .body_create_evaluation import BodyCreateEvaluation
from .body_localize import BodyLocalize
from .body_localize_verification import BodyLocalizeVerification
from .check_out import CheckOut
from .database_list import DatabaseList
from .database_out import DatabaseOut
from .database_size import DatabaseSize
from .database_stats import DatabaseStats
from .dataset_out import DatasetOut
from .dataset_out_model_format_type_0 import DatasetOutModelFormatType0
from .dataset_page import DatasetPage
from .error_code import ErrorCode
from .error_detail import ErrorDetail
from .error_response import ErrorResponse
from .evaluation_out import EvaluationOut
from .evaluation_page import EvaluationPage
from .evaluation_result import EvaluationResult
from .graph_kind import GraphKind
from .health_out import HealthOut
from .inlier_keypoints_out import InlierKeypointsOut
from .job_status import JobStatus
from .keyframe_statistics import KeyframeStatistics
from .localize_out import LocalizeOut
from .localize_timing import LocalizeTiming
from .match_out import MatchOut
from .place_out import PlaceOut
from .point_statistics import PointStatistics
from .point_weights import PointWeights
from .pose_out import PoseOut
from .quartiles import Quartiles
from .ready_out import ReadyOut
from .ready_out_checks import ReadyOutChecks
from .ready_out_status import ReadyOutStatus
from .reduction_create import ReductionCreate
from .reduction_kind import ReductionKind
from .reduction_method import ReductionMethod
from .reduction_out import ReductionOut
from .reduction_page import ReductionPage
from .reduction_params import ReductionParams
from .reduction_result import ReductionResult
from .reduction_statistics import ReductionStatistics
from .reduction_statistics_params_type_0 import ReductionStatisticsParamsType0
from .runner_up_out import RunnerUpOut
from .top_view_camera import TopViewCamera
from .top_view_out import TopViewOut
from .version_evaluation import VersionEvaluation
from .version_evaluation_alignment_type_0 import VersionEvaluationAlignmentType0
from .version_evaluation_per_query_item import VersionEvaluationPerQueryItem
from .version_evaluation_timing_ms import VersionEvaluationTimingMs
from .version_list import VersionList
from .version_out import VersionOut
from .version_ref import VersionRef

__all__ = (
    "BodyCreateDataset",
    "BodyCreateEvaluation",
    "BodyLocalize",
    "BodyLocalizeVerification",
    "CheckOut",
    "DatabaseList",
    "DatabaseOut",
    "DatabaseSize",
    "DatabaseStats",
    "DatasetOut",
    "DatasetOutModelFormatType0",
    "DatasetPage",
    "ErrorCode",
    "ErrorDetail",
    "ErrorResponse",
    "EvaluationOut",
    "EvaluationPage",
    "EvaluationResult",
    "GraphKind",
    "HealthOut",
    "InlierKeypointsOut",
    "JobStatus",
    "KeyframeStatistics",
    "LocalizeOut",
    "LocalizeTiming",
    "MatchOut",
    "PlaceOut",
    "PointStatistics",
    "PointWeights",
    "PoseOut",
    "Quartiles",
    "ReadyOut",
    "ReadyOutChecks",
    "ReadyOutStatus",
    "ReductionCreate",
    "ReductionKind",
    "ReductionMethod",
    "ReductionOut",
    "ReductionPage",
    "ReductionParams",
    "ReductionResult",
    "ReductionStatistics",
    "ReductionStatisticsParamsType0",
    "RunnerUpOut",
    "TopViewCamera",
    "TopViewOut",
    "VersionEvaluation",
    "VersionEvaluationAlignmentType0",
    "VersionEvaluationPerQueryItem",
    "VersionEvaluationTimingMs",
    "VersionList",
    "VersionOut",
    "VersionRef",
)
