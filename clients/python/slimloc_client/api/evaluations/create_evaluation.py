from http import HTTPStatus
from typing import Any, cast
from urllib.parse import quote

import httpx

from ...client import AuthenticatedClient, Client
from ...types import Response, UNSET
from ... import errors

from ...models.body_create_evaluation import BodyCreateEvaluation
from ...models.error_response import ErrorResponse
from ...models.evaluation_out import EvaluationOut
from typing import cast



def _get_kwargs(
    *,
    body: BodyCreateEvaluation,

) -> dict[str, Any]:
    headers: dict[str, Any] = {}


    

    

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/evaluations",
    }

    _kwargs["files"] = body.to_multipart()

    headers["Content-Type"] = "multipart/form-data; boundary=+++"

    _kwargs["headers"] = headers
    return _kwargs



def _parse_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> ErrorResponse | EvaluationOut | None:
    if response.status_code == 202:
        response_202 = EvaluationOut.from_dict(response.json())



        return response_202

    if response.status_code == 401:
        response_401 = ErrorResponse.from_dict(response.json())



        return response_401

    if response.status_code == 403:
        response_403 = ErrorResponse.from_dict(response.json())



        return response_403

    if response.status_code == 404:
        response_404 = ErrorResponse.from_dict(response.json())



        return response_404

    if response.status_code == 413:
        response_413 = ErrorResponse.from_dict(response.json())



        return response_413

    if response.status_code == 422:
        response_422 = ErrorResponse.from_dict(response.json())



        return response_422

    if response.status_code == 429:
        response_429 = ErrorResponse.from_dict(response.json())



        return response_429

    if response.status_code == 500:
        response_500 = ErrorResponse.from_dict(response.json())



        return response_500

    if response.status_code == 503:
        response_503 = ErrorResponse.from_dict(response.json())



        return response_503

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> Response[ErrorResponse | EvaluationOut]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient,
    body: BodyCreateEvaluation,

) -> Response[ErrorResponse | EvaluationOut]:
    """ Queue an evaluation

     Check the versions and the archive (the dataset upload's checks: size, zip slip, links,
    member count, every photo decoded), store the queries and queue the job. Poll
    `GET /evaluations/{id}`; the result holds, per version, correctly / wrongly / not localized
    queries, registered poses, pose errors against the ground truth after a similarity
    alignment, query time percentiles and the version's size. Versions are only read.

    Args:
        body (BodyCreateEvaluation):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorResponse | EvaluationOut]
     """


    kwargs = _get_kwargs(
        body=body,

    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)

def sync(
    *,
    client: AuthenticatedClient,
    body: BodyCreateEvaluation,

) -> ErrorResponse | EvaluationOut | None:
    """ Queue an evaluation

     Check the versions and the archive (the dataset upload's checks: size, zip slip, links,
    member count, every photo decoded), store the queries and queue the job. Poll
    `GET /evaluations/{id}`; the result holds, per version, correctly / wrongly / not localized
    queries, registered poses, pose errors against the ground truth after a similarity
    alignment, query time percentiles and the version's size. Versions are only read.

    Args:
        body (BodyCreateEvaluation):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorResponse | EvaluationOut
     """


    return sync_detailed(
        client=client,
body=body,

    ).parsed

async def asyncio_detailed(
    *,
    client: AuthenticatedClient,
    body: BodyCreateEvaluation,

) -> Response[ErrorResponse | EvaluationOut]:
    """ Queue an evaluation

     Check the versions and the archive (the dataset upload's checks: size, zip slip, links,
    member count, every photo decoded), store the queries and queue the job. Poll
    `GET /evaluations/{id}`; the result holds, per version, correctly / wrongly / not localized
    queries, registered poses, pose errors against the ground truth after a similarity
    alignment, query time percentiles and the version's size. Versions are only read.

    Args:
        body (BodyCreateEvaluation):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorResponse | EvaluationOut]
     """


    kwargs = _get_kwargs(
        body=body,

    )

    response = await client.get_async_httpx_client().request(
        **kwargs
    )

    return _build_response(client=client, response=response)

async def asyncio(
    *,
    client: AuthenticatedClient,
    body: BodyCreateEvaluation,

) -> ErrorResponse | EvaluationOut | None:
    """ Queue an evaluation

     Check the versions and the archive (the dataset upload's checks: size, zip slip, links,
    member count, every photo decoded), store the queries and queue the job. Poll
    `GET /evaluations/{id}`; the result holds, per version, correctly / wrongly / not localized
    queries, registered poses, pose errors against the ground truth after a similarity
    alignment, query time percentiles and the version's size. Versions are only read.

    Args:
        body (BodyCreateEvaluation):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorResponse | EvaluationOut
     """


    return (await asyncio_detailed(
        client=client,
body=body,

    )).parsed
