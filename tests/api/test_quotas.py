"""Per-key limits: QUOTA_JOBS (429), QUOTA_BYTES (413) and LOCALIZE_RATE (429, token bucket),
each with a message naming the limit, on SQLite and PostgreSQL."""

# ruff: noqa: F811 -- fixtures imported from tests.api.access are redefined as arguments

from __future__ import annotations

import time

import pytest

from app.models import Job
from app.services.errors import LimitError
from app.services.keys import Caller
from app.services.quotas import LocalizeRateLimiter
from tests.api.access import World, photos_zip, tiny, world  # noqa: F401
from tests.api.conftest import new_key, storage_entries

WORLD_SETTINGS = {"quota_jobs": 2, "localize_rate": 0.5, "quota_bytes": 0}


def _reduction(world: World, token: str, name: str):  # type: ignore[no-untyped-def]
    return world.client.post(
        "/reductions",
        json={"dataset_id": world.dataset("admin"), "database": name, "kind": "keyframes"},
        headers={"Authorization": f"Bearer {token}"},
    )


def test_quota_jobs_counts_queued_and_running_jobs_per_key(world: World) -> None:
    _, token = new_key(world.client, "write")
    _, neighbour = new_key(world.client, "write")
    first, second = (_reduction(world, token, world.unique("q")) for _ in range(2))
    assert first.status_code == second.status_code == 202
    third = _reduction(world, token, world.unique("q"))
    assert third.status_code == 429, third.text
    assert third.headers["Retry-After"] == "30"
    error = third.json()["error"]
    assert error["code"] == "quota_jobs_exceeded" and "QUOTA_JOBS = 2" in error["message"]
    # Another key has its own count.
    assert _reduction(world, neighbour, world.unique("q")).status_code == 202
    # A finished (here: cancelled) job frees its slot.
    headers = {"Authorization": f"Bearer {token}"}
    cancelled = world.client.post(f"/reductions/{first.json()['id']}/cancel", headers=headers)
    assert cancelled.status_code == 202
    assert _reduction(world, token, world.unique("q")).status_code == 202
    # Uploads queue an index job: the same count.
    upload = world.client.post(
        "/datasets",
        files={"archive": ("b.zip", photos_zip(world.tiny["photos_dir"]), "application/zip")},
        data={"name": "box"},
        headers=headers,
    )
    assert upload.status_code == 429 and "QUOTA_JOBS" in upload.json()["error"]["message"]


def test_quota_bytes_refuses_an_upload_that_would_cross_it(world: World) -> None:
    _, token = new_key(world.client, "write")
    headers = {"Authorization": f"Bearer {token}"}
    archive = photos_zip(world.tiny["photos_dir"])
    upload_bytes = sum(path.stat().st_size for path in world.tiny["photos_dir"].iterdir())
    settings = world.client.app.state.settings  # type: ignore[attr-defined]
    settings.quota_bytes = int(upload_bytes * 1.5)  # room for one upload, not two
    try:
        first = world.client.post(
            "/datasets",
            files={"archive": ("b.zip", archive, "application/zip")},
            data={"name": "one"},
            headers=headers,
        )
        assert first.status_code == 201, first.text
        before = storage_entries(world.settings)
        second = world.client.post(
            "/datasets",
            files={"archive": ("b.zip", archive, "application/zip")},
            data={"name": "two"},
            headers=headers,
        )
        assert second.status_code == 413, second.text
        assert "Retry-After" not in second.headers  # waiting frees nothing; deleting does
        error = second.json()["error"]
        assert error["code"] == "quota_bytes_exceeded" and error["field"] == "archive"
        assert f"from {upload_bytes} over QUOTA_BYTES = {settings.quota_bytes}" in error["message"]
        assert storage_entries(world.settings) == before  # the refused upload left nothing
        # At the quota, a reduction (which adds bytes) is refused too ...
        settings.quota_bytes = upload_bytes
        refused = _reduction(world, token, world.unique("b"))
        assert refused.status_code == 413 and "QUOTA_BYTES" in refused.json()["error"]["message"]
        # ... until something is deleted (once its index job is over: no workers run here).
        with world.session() as session:
            session.get(Job, first.json()["job_id"]).status = "failed"  # type: ignore[union-attr]
            session.commit()
        deleted = world.client.delete(f"/datasets/{first.json()['id']}", headers=headers)
        assert deleted.status_code == 204
        assert _reduction(world, token, world.unique("b")).status_code == 202
    finally:
        settings.quota_bytes = 0


def test_localize_rate_is_a_token_bucket_per_key(world: World) -> None:
    name, _ = world.publish("admin")
    photo = world.tiny["photo"].read_bytes()

    def query(principal: str) -> int:
        response = world.client.post(
            "/localize",
            files={"image": ("q.jpg", photo, "image/jpeg")},
            data={"database": name},
            headers=world.headers(principal),
        )
        if response.status_code == 429:
            assert response.headers["Retry-After"] in ("1", "2")
            error = response.json()["error"]
            assert error["code"] == "localize_rate_exceeded"
            assert "LOCALIZE_RATE = 0.5 queries per second" in error["message"]
        return response.status_code

    # One query every 2 s, a burst of one: the second query at once is refused.
    assert [query("read"), query("read")] == [200, 429]
    assert query("write") == 200  # another key, another bucket
    time.sleep(2.1)
    assert query("read") == 200


def test_token_bucket_arithmetic() -> None:
    now = [100.0]
    limiter = LocalizeRateLimiter(0.5, clock=lambda: now[0])  # one query every 2 s, burst 1
    caller = Caller(key_id="k", scope="read")
    limiter.take(caller)
    with pytest.raises(LimitError) as refused:
        limiter.take(caller)
    assert refused.value.retry_after == 2
    now[0] += 1.5  # 0.75 of a token: 0.5 s to go
    with pytest.raises(LimitError) as refused:
        limiter.take(caller)
    assert refused.value.retry_after == 1
    now[0] += 0.5
    limiter.take(caller)
    unlimited = LocalizeRateLimiter(0.0)
    for _ in range(1000):
        unlimited.take(caller)
