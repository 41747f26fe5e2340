"""/localize: where was this photo taken?"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, File, Form, UploadFile

from app.api.auth import LocalizeCaller
from app.api.deps import LocalizersDep, ReadSessionDep, SettingsDep
from app.api.errors import error_responses, success_response
from app.services.localization import localize_photo
from schemas import DATABASE_NAME_PATTERN, SQL_INTEGER_MAX, LocalizeOut

router = APIRouter(tags=["localize"])


@router.post(
    "/localize",
    response_model=LocalizeOut,
    summary="Localize a photo",
    responses={
        **success_response(LocalizeOut),
        **error_responses(
            404,
            413,
            422,
            examples={
                404: ("not_found", "no database named 'landmarks'", "database"),
                422: ("invalid_input", "the uploaded image is empty", "image"),
            },
        ),
    },
)
def localize(
    session: ReadSessionDep,
    settings: SettingsDep,
    localizers: LocalizersDep,
    _caller: LocalizeCaller,
    image: Annotated[UploadFile, File(description="The query photo (JPEG, PNG, ...).")],
    database: Annotated[str, Form(pattern=DATABASE_NAME_PATTERN, description="The database name.")],
    version: Annotated[
        int | None,
        Form(ge=1, le=SQL_INTEGER_MAX, description="The version; the latest when omitted."),
    ] = None,
    verification: Annotated[
        Literal["default", "paper"],
        Form(
            description="`default`: fundamental matrix (MAGSAC++), a place needs >= 15 inliers "
            "and 1.5x the best other place's; `paper`: Havlena et al.'s homography rule (4 px, "
            ">= 100 inliers, ratio > 10 %). See docs/localization.md."
        ),
    ] = "default",
    inlier_keypoints: Annotated[
        bool,
        Form(
            description="Add `match.inlier_keypoints`: the verified keypoint pairs in both "
            "photos' pixels, for drawing the matches."
        ),
    ] = False,
) -> LocalizeOut:
    """Place recognition (tf-idf retrieval, two-view verification by the fundamental matrix)
    and, when the version has 3D points, the 6-DoF pose: the answer of `slimloc localize`, plus
    `database` and `version`. `reason` says why a place or a pose is missing."""
    answer = localize_photo(
        session=session,
        settings=settings,
        cache=localizers,
        database=database,
        version=version,
        image=image.file.read(),
        filename=image.filename or "query",
        verification=verification,
        inlier_keypoints=inlier_keypoints,
    )
    return LocalizeOut.model_validate(answer)
