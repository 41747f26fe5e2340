from http import HTTPStatus
from typing import Any, cast
from urllib.parse import quote

import httpx

from ...client import AuthenticatedClient, Client
from ...types import Response, UNSET
from ... import errors

from ...models.error_response import ErrorResponse
from ...models.version_list import VersionList
from typing import cast



def _get_kwargs(
    name: str,

) -> dict[str, Any]:
    

    

    

    _kwargs: dict[str, Any] = {
        "method": "get",
        "url": "/databases/{name}/versions".format(name=quote(str(name), safe=""),),
    }


    return _kwargs



def _parse_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> ErrorResponse | VersionList | None:
    if response.status_code == 200:
        response_200 = VersionList.from_dict(response.json())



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


def _build_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> Response[ErrorResponse | VersionList]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    name: str,
    *,
    client: AuthenticatedClient,

) -> Response[ErrorResponse | VersionList]:
    """ List the versions of a database

     Every published version's manifest, newest first (the highest version number): the first
    item is the latest, the version `POST /localize` uses when none is given. Not paged:
    `KEEP_VERSIONS` bounds how many a database keeps.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorResponse | VersionList]
     """


    kwargs = _get_kwargs(
        name=name,

    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)

def sync(
    name: str,
    *,
    client: AuthenticatedClient,

) -> ErrorResponse | VersionList | None:
    """ List the versions of a database

     Every published version's manifest, newest first (the highest version number): the first
    item is the latest, the version `POST /localize` uses when none is given. Not paged:
    `KEEP_VERSIONS` bounds how many a database keeps.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorResponse | VersionList
     """


    return sync_detailed(
        name=name,
client=client,

    ).parsed

async def asyncio_detailed(
    name: str,
    *,
    client: AuthenticatedClient,

) -> Response[ErrorResponse | VersionList]:
    """ List the versions of a database

     Every published version's manifest, newest first (the highest version number): the first
    item is the latest, the version `POST /localize` uses when none is given. Not paged:
    `KEEP_VERSIONS` bounds how many a database keeps.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorResponse | VersionList]
     """


    kwargs = _get_kwargs(
        name=name,

    )

    response = await client.get_async_httpx_client().request(
        **kwargs
    )

    return _build_response(client=client, response=response)

async def asyncio(
    name: str,
    *,
    client: AuthenticatedClient,

) -> ErrorResponse | VersionList | None:
    """ List the versions of a database

     Every published version's manifest, newest first (the highest version number): the first
    item is the latest, the version `POST /localize` uses when none is given. Not paged:
    `KEEP_VERSIONS` bounds how many a database keeps.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorResponse | VersionList
     """


    return (await asyncio_detailed(
        name=name,
client=client,

    )).parsed
