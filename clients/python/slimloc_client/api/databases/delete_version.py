from http import HTTPStatus
from typing import Any, cast
from urllib.parse import quote

import httpx

from ...client import AuthenticatedClient, Client
from ...types import Response, UNSET
from ... import errors

from ...models.error_response import ErrorResponse
from typing import cast



def _get_kwargs(
    name: str,
    version: int,

) -> dict[str, Any]:
    

    

    

    _kwargs: dict[str, Any] = {
        "method": "delete",
        "url": "/databases/{name}/versions/{version}".format(name=quote(str(name), safe=""),version=quote(str(version), safe=""),),
    }


    return _kwargs



def _parse_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> Any | ErrorResponse | None:
    if response.status_code == 204:
        response_204 = cast(Any, None)
        return response_204

    if response.status_code == 401:
        response_401 = ErrorResponse.from_dict(response.json())



        return response_401

    if response.status_code == 403:
        response_403 = ErrorResponse.from_dict(response.json())



        return response_403

    if response.status_code == 404:
        response_404 = ErrorResponse.from_dict(response.json())



        return response_404

    if response.status_code == 409:
        response_409 = ErrorResponse.from_dict(response.json())



        return response_409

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


def _build_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> Response[Any | ErrorResponse]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    name: str,
    version: int,
    *,
    client: AuthenticatedClient,

) -> Response[Any | ErrorResponse]:
    """ Delete a version

     The database's owner or an admin deletes one version. 409 (naming the job) while a
    queued or running evaluation reads it. `POST /localize` without a version then answers
    from the newest version left.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).
        version (int): The version number (1, 2, ...).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Any | ErrorResponse]
     """


    kwargs = _get_kwargs(
        name=name,
version=version,

    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)

def sync(
    name: str,
    version: int,
    *,
    client: AuthenticatedClient,

) -> Any | ErrorResponse | None:
    """ Delete a version

     The database's owner or an admin deletes one version. 409 (naming the job) while a
    queued or running evaluation reads it. `POST /localize` without a version then answers
    from the newest version left.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).
        version (int): The version number (1, 2, ...).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Any | ErrorResponse
     """


    return sync_detailed(
        name=name,
version=version,
client=client,

    ).parsed

async def asyncio_detailed(
    name: str,
    version: int,
    *,
    client: AuthenticatedClient,

) -> Response[Any | ErrorResponse]:
    """ Delete a version

     The database's owner or an admin deletes one version. 409 (naming the job) while a
    queued or running evaluation reads it. `POST /localize` without a version then answers
    from the newest version left.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).
        version (int): The version number (1, 2, ...).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Any | ErrorResponse]
     """


    kwargs = _get_kwargs(
        name=name,
version=version,

    )

    response = await client.get_async_httpx_client().request(
        **kwargs
    )

    return _build_response(client=client, response=response)

async def asyncio(
    name: str,
    version: int,
    *,
    client: AuthenticatedClient,

) -> Any | ErrorResponse | None:
    """ Delete a version

     The database's owner or an admin deletes one version. 409 (naming the job) while a
    queued or running evaluation reads it. `POST /localize` without a version then answers
    from the newest version left.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).
        version (int): The version number (1, 2, ...).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Any | ErrorResponse
     """


    return (await asyncio_detailed(
        name=name,
version=version,
client=client,

    )).parsed
