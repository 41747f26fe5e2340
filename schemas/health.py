"""Liveness and readiness."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class HealthOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"status": "ok"}]})

    status: Literal["ok"]


class CheckOut(BaseModel):
    ok: bool
    detail: str = Field(description="What was checked, or why it failed.")


class ReadyOut(BaseModel):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "status": "ready",
                    "checks": {
                        "database": {"ok": True, "detail": "sqlite: SELECT 1"},
                        "queue": {"ok": True, "detail": "embedded: 2 worker processes alive"},
                        "storage": {"ok": True, "detail": "data/artifacts is writable"},
                    },
                }
            ]
        }
    )

    status: Literal["ready", "unavailable"]
    checks: dict[str, CheckOut] = Field(description="`database`, `queue` and `storage`.")
