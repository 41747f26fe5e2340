"""What every request leaves behind: a request id and a latency observation; ``GET /metrics``.

Each request gets an id: the client's ``X-Request-ID`` when it is a sane token (1-128 of
``A-Z a-z 0-9 . _ : -``), else a new one. It is returned as the ``X-Request-ID`` response
header and carried by every log record written while the request is served (app.logs). The
latency of each request is observed by route template, method and status (app.metrics).

``GET /metrics`` (Prometheus text format, not in the OpenAPI spec) needs a read-scope API key
as ``Authorization: Bearer <key>``, the way Prometheus' ``authorization`` scrape option sends
it; ``METRICS_PUBLIC=true`` lets anyone who reaches the port read it.
"""

from __future__ import annotations

import logging
import re
import time
import uuid
from typing import Annotated, Any

from fastapi import APIRouter, Depends, FastAPI, Request
from fastapi.responses import Response
from starlette.datastructures import MutableHeaders
from starlette.routing import Match, Mount, Route
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app import metrics
from app.api.auth import CredentialsDep, authorize
from app.api.deps import DatabaseSlotDep, ReadSessionDep
from app.jobs import count_unfinished
from app.logs import REQUEST_ID

logger = logging.getLogger(__name__)

REQUEST_ID_HEADER = "X-Request-ID"
_REQUEST_ID_PATTERN = re.compile(r"[A-Za-z0-9._:-]{1,128}")
# The route label of a request no route matched: one label, whatever the path (no cardinality
# blow-up from scanners).
UNMATCHED_ROUTE = "<unmatched>"


def request_id_of(scope: Scope) -> str:
    """The client's ``X-Request-ID`` if it is a sane token, else a new random one."""
    for name, value in scope.get("headers", ()):
        if name == b"x-request-id":
            candidate = value.decode("latin-1")
            if _REQUEST_ID_PATTERN.fullmatch(candidate):
                return candidate
            break
    return uuid.uuid4().hex


def _template_pattern(template: str) -> re.Pattern[str]:
    parts = re.split(r"(\{[^/]+?\})", template)
    return re.compile(
        "".join("[^/]+" if part.startswith("{") else re.escape(part) for part in parts)
    )


def _spec_templates(application: Any) -> list[tuple[re.Pattern[str], str]]:
    """The spec's path templates as patterns, static ones first (made once per app)."""
    cached = getattr(application.state, "route_patterns", None)
    if cached is None:
        paths = sorted(application.openapi().get("paths", {}), key=lambda p: p.count("{"))
        cached = [(_template_pattern(path), path) for path in paths]
        application.state.route_patterns = cached
    return cached


def route_template(scope: Scope, arrived: Scope) -> str:
    """The template of the route that served a request: ``/reductions/{job_id}``; a mount's
    path plus ``/{path}``; :data:`UNMATCHED_ROUTE` when no route matches.

    ``scope`` is the request's scope after routing (FastAPI's routes put themselves in it),
    ``arrived`` its routing fields as they arrived. A request that a plain route or a mount
    served, or that was answered before routing (413 from the body limit), is matched here:
    against the top-level routes and mounts, then the spec's path templates."""
    route = scope.get("route")
    if route is not None and hasattr(route, "path"):
        return str(route.path)
    application = scope.get("app")
    if application is None:
        return UNMATCHED_ROUTE
    for candidate in application.router.routes:
        if isinstance(candidate, Route | Mount) and candidate.matches(arrived)[0] is Match.FULL:
            return f"{candidate.path}/{{path}}" if isinstance(candidate, Mount) else candidate.path
    path = arrived.get("path", "")
    for pattern, template in _spec_templates(application):
        if pattern.fullmatch(path):
            return template
    return UNMATCHED_ROUTE


class RequestObservationMiddleware:
    """Request id in, ``X-Request-ID`` out, one latency observation per request."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        request_id = request_id_of(scope)
        token = REQUEST_ID.set(request_id)
        # Routing rewrites root_path for a mount: keep what matching needs as it arrived.
        arrived = {
            key: scope[key] for key in ("type", "path", "method", "root_path") if key in scope
        }
        started = time.perf_counter()
        status = 500  # what the client gets when the app raises before it answers

        async def send_with_id(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = int(message["status"])
                MutableHeaders(scope=message).append(REQUEST_ID_HEADER, request_id)
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            seconds = time.perf_counter() - started
            try:
                route = route_template(scope, arrived)
            except Exception:  # a label must never fail the request it describes
                logger.exception("no route label for %s", arrived.get("path"))
                route = UNMATCHED_ROUTE
            metrics.request_served(
                method=scope["method"], route=route, status=status, seconds=seconds
            )
            REQUEST_ID.reset(token)


def require_metrics_reader(
    request: Request, credentials: CredentialsDep, _slot: DatabaseSlotDep
) -> None:
    """A read-scope key, unless ``METRICS_PUBLIC`` opens /metrics to anyone."""
    if not request.app.state.settings.metrics_public:
        authorize(request, credentials, "read")


router = APIRouter(include_in_schema=False)


@router.get("/metrics")
def read_metrics(
    session: ReadSessionDep, _reader: Annotated[None, Depends(require_metrics_reader)]
) -> Response:
    body, content_type = metrics.render(lambda: count_unfinished(session=session))
    return Response(body, media_type=content_type)


def install_observability(application: FastAPI) -> None:
    """The request-observing middleware and ``GET /metrics``."""
    application.add_middleware(RequestObservationMiddleware)
    application.include_router(router)
