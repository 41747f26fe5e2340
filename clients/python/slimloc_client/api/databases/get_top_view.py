from http import HTTPStatus
from typing import Any, cast
from urllib.parse import quote

import httpx

from ...client import AuthenticatedClient, Client
from ...types import Response, UNSET
from ... import errors

from ...models.error_response import ErrorResponse
from ...models.top_view_out import TopViewOut
from ...types import UNSET, Unset
from typing import cast



def _get_kwargs(
    name: str,
    version: int,
    *,
    place: None | str | Unset = UNSET,

) -> dict[str, Any]:
    

    

    params: dict[str, Any] = {}

    json_place: None | str | Unset
    if isinstance(place, Unset):
        json_place = UNSET
    else:
        json_place = place
    params["place"] = json_place


    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}


    _kwargs: dict[str, Any] = {
        "method": "get",
        "url": "/databases/{name}/versions/{version}/top-view".format(name=quote(str(name), safe=""),version=quote(str(version), safe=""),),
        "params": params,
    }


    return _kwargs



def _parse_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> ErrorResponse | TopViewOut | None:
    if response.status_code == 200:
        response_200 = TopViewOut.from_dict(response.json())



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


def _build_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> Response[ErrorResponse | TopViewOut]:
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
    place: None | str | Unset = UNSET,

) -> Response[ErrorResponse | TopViewOut]:
    """ Get a place's top view

     The place's 3D points and database cameras on the ground plane, and the `basis` that
    puts any world point there, e.g. a localized photo's `pose.center`: what the web page draws
    under a localization. 422 naming `version` when the version has no 3D points.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).
        version (int): The version number (1, 2, ...).
        place (None | str | Unset): The place (as `location` of `POST /localize` names it); the
            place with the most 3D points when omitted.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorResponse | TopViewOut]
     """


    kwargs = _get_kwargs(
        name=name,
version=version,
place=place,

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
    place: None | str | Unset = UNSET,

) -> ErrorResponse | TopViewOut | None:
    """ Get a place's top view

     The place's 3D points and database cameras on the ground plane, and the `basis` that
    puts any world point there, e.g. a localized photo's `pose.center`: what the web page draws
    under a localization. 422 naming `version` when the version has no 3D points.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).
        version (int): The version number (1, 2, ...).
        place (None | str | Unset): The place (as `location` of `POST /localize` names it); the
            place with the most 3D points when omitted.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorResponse | TopViewOut
     """


    return sync_detailed(
        name=name,
version=version,
client=client,
place=place,

    ).parsed

async def asyncio_detailed(
    name: str,
    version: int,
    *,
    client: AuthenticatedClient,
    place: None | str | Unset = UNSET,

) -> Response[ErrorResponse | TopViewOut]:
    """ Get a place's top view

     The place's 3D points and database cameras on the ground plane, and the `basis` that
    puts any world point there, e.g. a localized photo's `pose.center`: what the web page draws
    under a localization. 422 naming `version` when the version has no 3D points.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).
        version (int): The version number (1, 2, ...).
        place (None | str | Unset): The place (as `location` of `POST /localize` names it); the
            place with the most 3D points when omitted.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorResponse | TopViewOut]
     """


    kwargs = _get_kwargs(
        name=name,
version=version,
place=place,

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
    place: None | str | Unset = UNSET,

) -> ErrorResponse | TopViewOut | None:
    """ Get a place's top view

     The place's 3D points and database cameras on the ground plane, and the `basis` that
    puts any world point there, e.g. a localized photo's `pose.center`: what the web page draws
    under a localization. 422 naming `version` when the version has no 3D points.

    Args:
        name (str): The database's name (lower-case letters, digits, `.`, `_`, `-`).
        version (int): The version number (1, 2, ...).
        place (None | str | Unset): The place (as `location` of `POST /localize` names it); the
            place with the most 3D points when omitted.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorResponse | TopViewOut
     """


    return (await asyncio_detailed(
        name=name,
version=version,
client=client,
place=place,

    )).parsed
