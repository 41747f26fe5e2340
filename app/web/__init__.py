"""The web page at ``/``: static files of this package (plain HTML, CSS and JavaScript modules,
no build step) that use only the public JSON API, as any other client would; and the API's
``/docs`` (Swagger UI) and ``/redoc`` pages, whose scripts are vendored in ``static/vendor/``
(versions and licences in its README): they work on a network without the internet."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, FastAPI
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles

STATIC_DIR = Path(__file__).resolve().parent / "static"
# Where the vendored Swagger UI and ReDoc files are served (the /web mount of STATIC_DIR).
VENDOR_URL = "/web/vendor"

router = APIRouter(include_in_schema=False)


@router.get("/")
def index_page() -> FileResponse:
    return FileResponse(STATIC_DIR / "index.html", media_type="text/html")


@router.get("/docs")
def swagger_ui_page() -> HTMLResponse:
    return get_swagger_ui_html(
        openapi_url="/openapi.json",
        title="slimloc API",
        swagger_js_url=f"{VENDOR_URL}/swagger-ui-bundle.js",
        swagger_css_url=f"{VENDOR_URL}/swagger-ui.css",
        swagger_favicon_url=f"{VENDOR_URL}/favicon-32x32.png",
        # No badge from validator.swagger.io: the page makes no request beyond this server.
        swagger_ui_parameters={"validatorUrl": None},
    )


@router.get("/redoc")
def redoc_page() -> HTMLResponse:
    return get_redoc_html(
        openapi_url="/openapi.json",
        title="slimloc API",
        redoc_js_url=f"{VENDOR_URL}/redoc.standalone.js",
        redoc_favicon_url=f"{VENDOR_URL}/favicon-32x32.png",
        with_google_fonts=False,
    )


def install_web_page(application: FastAPI) -> None:
    """Serve the page at ``/``, ``/docs`` and ``/redoc``, and their scripts and styles under
    ``/web/``. The application is made with ``docs_url=None, redoc_url=None`` (FastAPI's own
    pages load their scripts from a CDN)."""
    application.include_router(router)
    application.mount("/web", StaticFiles(directory=STATIC_DIR), name="web")
