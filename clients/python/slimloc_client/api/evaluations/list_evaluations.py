from http import HTTPStatus
from typing import Any, cast
from urllib.parse import quote

import httpx

from ...client import AuthenticatedClient, Client
from ...types import Response, UNSET
from ... import errors

from ...models.error_response import ErrorResponse
from ...models.evaluation_page import EvaluationPage
from ...models.job_status import JobStatus
from ...types import UNSET, Unset
from typing import cast



def _get_kwargs(
    *,
    status: list[JobStatus] | None | Unset = UNSET,
    limit: int | Unset = 50,
    offset: int | Unset = 0,

) -> dict[str, Any]:
    

    

    params: dict[str, Any] = {}

    json_status: list[str] | None | Unset
    if isinstance(status, Unset):
        json_status = UNSET
    elif isinstance(status, list):
        json_status = []
        for status_type_0_item_data in status:
            status_type_0_item = status_type_0_item_data.value
            json_status.append(status_type_0_item)


    else:
        json_status = status
    params["status"] = json_status

    params["limit"] = limit

    params["offset"] = offset


    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}


    _kwargs: dict[str, Any] = {
        "method": "get",
        "url": "/evaluations",
        "params": params,
    }


    return _kwargs



def _parse_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> ErrorResponse | EvaluationPage | None:
    if response.status_code == 200:
        response_200 = EvaluationPage.from_dict(response.json())



        return response_200

    if response.status_code == 401:
        response_401 = ErrorResponse.from_dict(response.json())



        return response_401

    if response.status_code == 403:
        response_403 = ErrorResponse.from_dict(response.json())



        return response_403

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


def _build_response(*, client: AuthenticatedClient | Client, response: httpx.Response) -> Response[ErrorResponse | EvaluationPage]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient,
    status: list[JobStatus] | None | Unset = UNSET,
    limit: int | Unset = 50,
    offset: int | Unset = 0,

) -> Response[ErrorResponse | EvaluationPage]:
    """ List evaluations

     Evaluation jobs, newest first. Offset pagination: `total` counts every matching job;
    the next page starts at `offset + limit` while that is below `total`.

    Args:
        status (list[JobStatus] | None | Unset): Only rows with these statuses (repeat the
            parameter for several).
        limit (int | Unset): Page size: rows in `items`, at most 500. Default: 50.
        offset (int | Unset): Rows to skip (newest first); the next page starts at `offset +
            limit`. Default: 0.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorResponse | EvaluationPage]
     """


    kwargs = _get_kwargs(
        status=status,
limit=limit,
offset=offset,

    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)

def sync(
    *,
    client: AuthenticatedClient,
    status: list[JobStatus] | None | Unset = UNSET,
    limit: int | Unset = 50,
    offset: int | Unset = 0,

) -> ErrorResponse | EvaluationPage | None:
    """ List evaluations

     Evaluation jobs, newest first. Offset pagination: `total` counts every matching job;
    the next page starts at `offset + limit` while that is below `total`.

    Args:
        status (list[JobStatus] | None | Unset): Only rows with these statuses (repeat the
            parameter for several).
        limit (int | Unset): Page size: rows in `items`, at most 500. Default: 50.
        offset (int | Unset): Rows to skip (newest first); the next page starts at `offset +
            limit`. Default: 0.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorResponse | EvaluationPage
     """


    return sync_detailed(
        client=client,
status=status,
limit=limit,
offset=offset,

    ).parsed

async def asyncio_detailed(
    *,
    client: AuthenticatedClient,
    status: list[JobStatus] | None | Unset = UNSET,
    limit: int | Unset = 50,
    offset: int | Unset = 0,

) -> Response[ErrorResponse | EvaluationPage]:
    """ List evaluations

     Evaluation jobs, newest first. Offset pagination: `total` counts every matching job;
    the next page starts at `offset + limit` while that is below `total`.

    Args:
        status (list[JobStatus] | None | Unset): Only rows with these statuses (repeat the
            parameter for several).
        limit (int | Unset): Page size: rows in `items`, at most 500. Default: 50.
        offset (int | Unset): Rows to skip (newest first); the next page starts at `offset +
            limit`. Default: 0.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorResponse | EvaluationPage]
     """


    kwargs = _get_kwargs(
        status=status,
limit=limit,
offset=offset,

    )

    response = await client.get_async_httpx_client().request(
        **kwargs
    )

    return _build_response(client=client, response=response)

async def asyncio(
    *,
    client: AuthenticatedClient,
    status: list[JobStatus] | None | Unset = UNSET,
    limit: int | Unset = 50,
    offset: int | Unset = 0,

) -> ErrorResponse | EvaluationPage | None:
    """ List evaluations

     Evaluation jobs, newest first. Offset pagination: `total` counts every matching job;
    the next page starts at `offset + limit` while that is below `total`.

    Args:
        status (list[JobStatus] | None | Unset): Only rows with these statuses (repeat the
            parameter for several).
        limit (int | Unset): Page size: rows in `items`, at most 500. Default: 50.
        offset (int | Unset): Rows to skip (newest first); the next page starts at `offset +
            limit`. Default: 0.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorResponse | EvaluationPage
     """


    return (await asyncio_detailed(
        client=client,
status=status,
limit=limit,
offset=offset,

    )).parsed
