"""The web page at ``/``: static files of this package (plain HTML, CSS and JavaScript modules,
no build step) that use only the public JSON API, as any other client would."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

STATIC_DIR = Path(__file__).resolve().parent / "static"

router = APIRouter(include_in_schema=False)


@router.get("/")
def index_page() -> FileResponse:
    return FileResponse(STATIC_DIR / "index.html", media_type="text/html")


def install_web_page(application: FastAPI) -> None:
    """Serve the page at ``/`` and its scripts and styles under ``/web/``."""
    application.include_router(router)
    application.mount("/web", StaticFiles(directory=STATIC_DIR), name="web")
