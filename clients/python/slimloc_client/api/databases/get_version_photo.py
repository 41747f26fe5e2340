from http import HTTPStatus
from typing import Any, cast
from urllib.parse import quote

import httpx

from ...client import AuthenticatedClient, Client
from ...types import Response, UNSET
from ... import errors

from ...models.error_response import ErrorResponse
from ...types import File, FileTypes
from ...types import UNSET, Unset
from io import BytesIO
from typing import cast



def _get_kwargs(
    name: str,
    version: int,
    image: str,
    *,
    max_size: int | Unset = 1024,

) -> dict[str, Any]:
    

    

    params: dict[str, Any] = {}

    params["max_size"] = max_size


    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}


    _kwargs: dict[str, Any] = {
        "method": "get",
        "url": "/databases/{name}/versions/{version}/images/{image}".format(name=quote(str(name), safe=""),version=quote(str(version), safe=""),image=quote(str(image), safe=""),),
        "params": params,
    }


    return _kwargs



def _parse_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> ErrorResponse | File | None:
    if response.status_code == 200:
        response_200 = File(
             payload = BytesIO(response.content)
        )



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

    if response.status_code == 422:
        response_422 = ErrorResponse.from_dict(response.json())



        return response_422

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


def _build_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> Response[ErrorResponse | File]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    name: str,
    version: int,
    image: str,
    *,
    client: AuthenticatedClient,
    max_size: int | Unset = 1024,

) -> Response[ErrorResponse | File]:
    """ Get a database photo

     The photo behind a database image, from the version's source dataset, e.g. to show the
    matched photo of a localization beside the query. Its pixels are those of
    `inlier_keypoints` scaled by `max_size` over the longer of `database_size`.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).
        version (int): The version number (1, 2, ...).
        image (str): An image name of the version, as `match.image` of `POST /localize` names it
            (`place/file.jpg` for several places).
        max_size (int | Unset): Long side of the answer in pixels. Default: 1024.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorResponse | File]
     """


    kwargs = _get_kwargs(
        name=name,
version=version,
image=image,
max_size=max_size,

    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)

def sync(
    name: str,
    version: int,
    image: str,
    *,
    client: AuthenticatedClient,
    max_size: int | Unset = 1024,

) -> ErrorResponse | File | None:
    """ Get a database photo

     The photo behind a database image, from the version's source dataset, e.g. to show the
    matched photo of a localization beside the query. Its pixels are those of
    `inlier_keypoints` scaled by `max_size` over the longer of `database_size`.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).
        version (int): The version number (1, 2, ...).
        image (str): An image name of the version, as `match.image` of `POST /localize` names it
            (`place/file.jpg` for several places).
        max_size (int | Unset): Long side of the answer in pixels. Default: 1024.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorResponse | File
     """


    return sync_detailed(
        name=name,
version=version,
image=image,
client=client,
max_size=max_size,

    ).parsed

async def asyncio_detailed(
    name: str,
    version: int,
    image: str,
    *,
    client: AuthenticatedClient,
    max_size: int | Unset = 1024,

) -> Response[ErrorResponse | File]:
    """ Get a database photo

     The photo behind a database image, from the version's source dataset, e.g. to show the
    matched photo of a localization beside the query. Its pixels are those of
    `inlier_keypoints` scaled by `max_size` over the longer of `database_size`.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).
        version (int): The version number (1, 2, ...).
        image (str): An image name of the version, as `match.image` of `POST /localize` names it
            (`place/file.jpg` for several places).
        max_size (int | Unset): Long side of the answer in pixels. Default: 1024.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorResponse | File]
     """


    kwargs = _get_kwargs(
        name=name,
version=version,
image=image,
max_size=max_size,

    )

    response = await client.get_async_httpx_client().request(
        **kwargs
    )

    return _build_response(client=client, response=response)

async def asyncio(
    name: str,
    version: int,
    image: str,
    *,
    client: AuthenticatedClient,
    max_size: int | Unset = 1024,

) -> ErrorResponse | File | None:
    """ Get a database photo

     The photo behind a database image, from the version's source dataset, e.g. to show the
    matched photo of a localization beside the query. Its pixels are those of
    `inlier_keypoints` scaled by `max_size` over the longer of `database_size`.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).
        version (int): The version number (1, 2, ...).
        image (str): An image name of the version, as `match.image` of `POST /localize` names it
            (`place/file.jpg` for several places).
        max_size (int | Unset): Long side of the answer in pixels. Default: 1024.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorResponse | File
     """


    return (await asyncio_detailed(
        name=name,
version=version,
image=image,
client=client,
max_size=max_size,

    )).parsed
