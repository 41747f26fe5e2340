"""/healthz (the process is up) and /readyz (its database, queue and storage answer, and the
storage has at least ``MIN_FREE_BYTES`` free)."""

from __future__ import annotations

import os
import shutil
import tempfile

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from sqlalchemy import text

from app.api.deps import ReadSessionDep, SettingsDep, StoreDep
from app.api.errors import example_of
from app.queue import get_queue
from schemas import CheckOut, HealthOut, ReadyOut

router = APIRouter(tags=["health"])


@router.get(
    "/healthz",
    response_model=HealthOut,
    summary="Liveness",
    responses={
        200: {
            "description": "The process is up",
            "content": {"application/json": {"example": example_of(HealthOut)}},
        }
    },
)
def healthz() -> HealthOut:
    """Liveness: the process answers HTTP (checks nothing else; no key needed)."""
    return HealthOut(status="ok")


def _check(action) -> CheckOut:  # type: ignore[no-untyped-def]
    try:
        return CheckOut(ok=True, detail=action())
    except Exception as error:  # noqa: BLE001 -- any failure means "not ready", with its reason
        return CheckOut(ok=False, detail=f"{type(error).__name__}: {error}")


_UNAVAILABLE_EXAMPLE = {
    "status": "unavailable",
    "checks": {
        **example_of(ReadyOut)["checks"],
        "queue": {"ok": False, "detail": "ConnectionError: Error 111 connecting to redis:6379"},
    },
}


@router.get(
    "/readyz",
    response_model=ReadyOut,
    summary="Readiness",
    responses={
        200: {
            "description": "Database, queue and storage all answer",
            "content": {"application/json": {"example": example_of(ReadyOut)}},
        },
        503: {
            "model": ReadyOut,
            "description": "One of them does not (each check says why)",
            "content": {"application/json": {"example": _UNAVAILABLE_EXAMPLE}},
        },
    },
)
def readyz(
    request: Request, session: ReadSessionDep, settings: SettingsDep, store: StoreDep
) -> JSONResponse:
    """Readiness: the database answers `SELECT 1`, the queue answers (Redis `PING`, or the
    embedded worker processes are alive) and the storage is writable with `MIN_FREE_BYTES`
    free; 503 with each check's reason otherwise (no key needed)."""

    def database() -> str:
        session.execute(text("SELECT 1"))
        return f"{session.get_bind().dialect.name}: SELECT 1"

    def queue() -> str:
        get_queue(settings).check()
        if settings.queue_url is not None:
            return "redis: PING"
        pool = getattr(request.app.state, "worker_pool", None)
        alive = 0
        for pid in pool.pids if pool is not None else []:
            try:
                os.kill(pid, 0)
                alive += 1
            except OSError:
                pass
        if settings.workers > 0 and alive == 0:
            raise RuntimeError("no embedded worker process is alive")
        return f"embedded: {alive} worker processes alive"

    def storage() -> str:
        store.staging_root.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=store.staging_root, prefix="ready-"):
            pass
        free = shutil.disk_usage(store.root).free
        mib = 1024**2
        if free < settings.min_free_bytes:
            raise RuntimeError(
                f"{store.root} has {free // mib} MiB free, below MIN_FREE_BYTES "
                f"({settings.min_free_bytes // mib} MiB)"
            )
        return f"{store.root} is writable, {free // mib} MiB free"

    checks = {"database": _check(database), "queue": _check(queue), "storage": _check(storage)}
    ready = all(check.ok for check in checks.values())
    body = ReadyOut(status="ready" if ready else "unavailable", checks=checks)
    return JSONResponse(body.model_dump(), status_code=200 if ready else 503)
