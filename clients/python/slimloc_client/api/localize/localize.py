from http import HTTPStatus
from typing import Any, cast
from urllib.parse import quote

import httpx

from ...client import AuthenticatedClient, Client
from ...types import Response, UNSET
from ... import errors

from ...models.body_localize import BodyLocalize
from ...models.error_response import ErrorResponse
from ...models.localize_out import LocalizeOut
from typing import cast



def _get_kwargs(
    *,
    body: BodyLocalize,

) -> dict[str, Any]:
    headers: dict[str, Any] = {}


    

    

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/localize",
    }

    _kwargs["files"] = body.to_multipart()

    headers["Content-Type"] = "multipart/form-data; boundary=+++"

    _kwargs["headers"] = headers
    return _kwargs



def _parse_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> ErrorResponse | LocalizeOut | None:
    if response.status_code == 200:
        response_200 = LocalizeOut.from_dict(response.json())



        return response_200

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


def _build_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> Response[ErrorResponse | LocalizeOut]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient,
    body: BodyLocalize,

) -> Response[ErrorResponse | LocalizeOut]:
    """ Localize a photo

     Place recognition (tf-idf retrieval, two-view verification by the fundamental matrix)
    and, when the version has 3D points, the 6-DoF pose: the answer of `slimloc localize`, plus
    `database` and `version`. `reason` says why a place or a pose is missing.

    Args:
        body (BodyLocalize):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorResponse | LocalizeOut]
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
    body: BodyLocalize,

) -> ErrorResponse | LocalizeOut | None:
    """ Localize a photo

     Place recognition (tf-idf retrieval, two-view verification by the fundamental matrix)
    and, when the version has 3D points, the 6-DoF pose: the answer of `slimloc localize`, plus
    `database` and `version`. `reason` says why a place or a pose is missing.

    Args:
        body (BodyLocalize):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorResponse | LocalizeOut
     """


    return sync_detailed(
        client=client,
body=body,

    ).parsed

async def asyncio_detailed(
    *,
    client: AuthenticatedClient,
    body: BodyLocalize,

) -> Response[ErrorResponse | LocalizeOut]:
    """ Localize a photo

     Place recognition (tf-idf retrieval, two-view verification by the fundamental matrix)
    and, when the version has 3D points, the 6-DoF pose: the answer of `slimloc localize`, plus
    `database` and `version`. `reason` says why a place or a pose is missing.

    Args:
        body (BodyLocalize):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorResponse | LocalizeOut]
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
    body: BodyLocalize,

) -> ErrorResponse | LocalizeOut | None:
    """ Localize a photo

     Place recognition (tf-idf retrieval, two-view verification by the fundamental matrix)
    and, when the version has 3D points, the 6-DoF pose: the answer of `slimloc localize`, plus
    `database` and `version`. `reason` says why a place or a pose is missing.

    Args:
        body (BodyLocalize):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorResponse | LocalizeOut
     """


    return (await asyncio_detailed(
        client=client,
body=body,

    )).parsed
