"""HTTP routers, one per resource; mounted once by :func:`app.main.create_app`."""

from app.api import databases, datasets, health, localize, reductions

ROUTERS = (
    datasets.router,
    reductions.router,
    databases.router,
    localize.router,
    health.router,
)

__all__ = ["ROUTERS"]
