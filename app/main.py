"""The FastAPI application: routers, the one error convention, and the service's lifespan.

On start-up the lifespan applies the alembic migrations and runs one recovery pass
(:func:`app.jobs.reconcile`: jobs whose process died, dead processes' staging folders, queued
jobs whose message was lost), and, in the embedded mode (``QUEUE_URL`` unset), starts the
worker processes that run jobs; on shutdown it stops them (each hands its running job back to
the queue). In scale-out (``QUEUE_URL=redis://...``) jobs run in ``slimloc worker`` processes,
whose recovery loops repeat that pass.
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import anyio
import anyio.to_thread
from fastapi import FastAPI
from fastapi.routing import APIRoute

from app.api import ROUTERS
from app.api.auth import install_auth
from app.api.errors import error_responses, install_error_handlers
from app.api.limits import BodySizeLimitMiddleware
from app.api.observability import install_observability
from app.api.read_cache import ReadCacheMiddleware, ResponseCache
from app.config import Settings, get_settings
from app.db import ChangeProbe, make_engine, migrate, session_factory
from app.openapi import API_DESCRIPTION, install_openapi
from app.services.localization import LocalizerCache
from app.store import ArtifactStore
from app.web import install_web_page
from schemas import API_VERSION

logger = logging.getLogger(__name__)

# Multipart overhead allowed on top of MAX_UPLOAD_BYTES (boundaries, headers, small fields).
_MULTIPART_OVERHEAD_BYTES = 1024 * 1024

# Routers of other areas, included when their module exists: (module, attribute).
# Evaluation (issue 6) adds POST /evaluations and GET /evaluations/{id} here.
OPTIONAL_ROUTERS = (("app.api.evaluations", "router"),)

TAGS = [
    {
        "name": "datasets",
        "description": "Upload photos (with an SfM model); indexing is a job.",
    },
    {"name": "reductions", "description": "Keyframe selection and point reduction jobs."},
    {"name": "databases", "description": "Published, immutable database versions."},
    {"name": "localize", "description": "Localize a photo against a database version."},
    {"name": "evaluations", "description": "Measure what a reduction costs in localization."},
    {"name": "health", "description": "Liveness and readiness probes."},
]


def _operation_id(route: APIRoute) -> str:
    # The function name: stable, readable, unique (checked by the OpenAPI test), and what a
    # generated client calls the method.
    return route.name


def _include_optional_routers(application: FastAPI) -> None:
    for module_name, attribute in OPTIONAL_ROUTERS:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as error:
            if error.name == module_name:
                continue
            raise
        application.include_router(getattr(module, attribute), responses=error_responses(500, 503))


@asynccontextmanager
async def _lifespan(application: FastAPI) -> AsyncIterator[None]:
    from app.jobs import reconcile
    from app.services.deletion import sweep
    from workers.queue import start_embedded_workers

    settings: Settings = application.state.settings
    # Sync endpoints run in anyio's thread pool; the engine's pool has a connection for each of
    # its threads (create_app), so a request never waits for a connection while a thread idles.
    anyio.to_thread.current_default_thread_limiter().total_tokens = settings.api_threads
    migrate(settings.database_url, connect_timeout_s=settings.db_connect_timeout_s)
    application.state.store.root.mkdir(parents=True, exist_ok=True)
    with application.state.session_factory() as session:
        done = reconcile(session=session, settings=settings)
        if done.get("recovered"):
            logger.warning("recovered %d job(s) whose process had died", done["recovered"])
        # Files a deletion left behind when its process died between the rows and the files.
        sweep(session=session, store=application.state.store, grace_s=settings.sweep_grace_s)
    application.state.worker_pool = (
        start_embedded_workers(settings) if settings.embedded and settings.workers > 0 else None
    )
    try:
        yield
    finally:
        pool = application.state.worker_pool
        if pool is not None:
            pool.stop()
        if application.state.change_probe is not None:
            application.state.change_probe.close()
        application.state.engine.dispose()


def create_app(settings: Settings | None = None) -> FastAPI:
    """The API for ``settings`` (the process's settings when None)."""
    settings = settings or get_settings()
    application = FastAPI(
        title="slimloc",
        version=API_VERSION,
        summary="Reduce image collections and SfM models to small location-recognition "
        "databases, and localize photos against them.",
        description=API_DESCRIPTION,
        openapi_tags=TAGS,
        generate_unique_id_function=_operation_id,
        lifespan=_lifespan,
        # /docs and /redoc are served from vendored files (app.web), not from a CDN.
        docs_url=None,
        redoc_url=None,
    )
    # The body is capped while it streams in, before a multipart parser spools it to disk.
    application.add_middleware(
        BodySizeLimitMiddleware,
        max_body_size=settings.max_upload_bytes + _MULTIPART_OVERHEAD_BYTES,
    )
    engine = make_engine(settings.database_url, pool_size=settings.api_threads)
    application.state.settings = settings
    application.state.engine = engine
    application.state.session_factory = session_factory(engine)
    application.state.read_session_factory = session_factory(engine, read_only=True)
    # Requests that use the database at once (app.api.deps.hold_database_slot); created outside
    # an event loop, anyio binds it to the loop that first waits on it.
    application.state.database_slots = anyio.Semaphore(settings.api_threads)
    application.state.store = ArtifactStore(settings.artifacts_dir)
    application.state.localizers = LocalizerCache()
    application.state.worker_pool = None
    install_error_handlers(application)
    install_openapi(application)
    install_auth(application)
    for router in ROUTERS:
        application.include_router(router, responses=error_responses(500, 503))
    _include_optional_routers(application)
    install_web_page(application)
    application.state.change_probe = None
    if settings.read_cache_bytes:
        # Inside the observing middleware: an answer from memory still gets its request id
        # and its latency observation.
        application.state.change_probe = ChangeProbe(settings.database_url)
        application.add_middleware(
            ReadCacheMiddleware,
            cache=ResponseCache(settings.read_cache_bytes),
            probe=application.state.change_probe,
        )
    # Added last: the outermost middleware, so a request's id and latency cover the others.
    install_observability(application)
    return application
