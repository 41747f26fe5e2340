"""Every operation x {no key, bad key, revoked key, read, write (owner), write (not owner),
admin} against the expected status, on SQLite and PostgreSQL; and the key itself never lands
in the database, the logs or an error body."""

# ruff: noqa: F811 -- fixtures imported from tests.api.access are redefined as arguments

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path

import httpx
import pytest
from sqlalchemy import MetaData, select

from tests.api.access import World, photos_zip, tiny, world  # noqa: F401

PRINCIPALS = ("none", "bad", "revoked", "read", "write", "other", "admin")
# "write" is the owner of every resource an operation acts on; "other" is a write key that
# owns none of them.
OPEN = {"read": 200, "write": 200, "other": 200, "admin": 200}


def _expect(**statuses: int) -> dict[str, int]:
    return {"none": 401, "bad": 401, "revoked": 401, **statuses}


Call = Callable[[World, str], httpx.Response]


def _as(w: World, principal: str) -> dict[str, str]:
    return w.headers(principal)


def upload_dataset(w: World, who: str) -> httpx.Response:
    return w.client.post(
        "/datasets",
        files={"archive": ("box.zip", photos_zip(w.tiny["photos_dir"]), "application/zip")},
        data={"name": "box"},
        headers=_as(w, who),
    )


def list_datasets(w: World, who: str) -> httpx.Response:
    return w.client.get("/datasets", headers=_as(w, who))


def get_dataset(w: World, who: str) -> httpx.Response:
    return w.client.get(f"/datasets/{w.dataset('write')}", headers=_as(w, who))


def delete_dataset(w: World, who: str) -> httpx.Response:
    return w.client.delete(f"/datasets/{w.dataset('write')}", headers=_as(w, who))


def reduce_into_owners_database(w: World, who: str) -> httpx.Response:
    name, _ = w.publish("write")
    return w.client.post(
        "/reductions",
        json={"dataset_id": w.dataset("write"), "database": name, "kind": "keyframes"},
        headers=_as(w, who),
    )


def list_reductions(w: World, who: str) -> httpx.Response:
    return w.client.get("/reductions", headers=_as(w, who))


def get_reduction(w: World, who: str) -> httpx.Response:
    return w.client.get(f"/reductions/{w.job('write', 'reduction')}", headers=_as(w, who))


def cancel_reduction(w: World, who: str) -> httpx.Response:
    job_id = w.job("write", "reduction")
    return w.client.post(f"/reductions/{job_id}/cancel", headers=_as(w, who))


def list_databases(w: World, who: str) -> httpx.Response:
    return w.client.get("/databases", headers=_as(w, who))


def list_versions(w: World, who: str) -> httpx.Response:
    name, _ = w.publish("write")
    return w.client.get(f"/databases/{name}/versions", headers=_as(w, who))


def get_version(w: World, who: str) -> httpx.Response:
    name, version = w.publish("write")
    return w.client.get(f"/databases/{name}/versions/{version}", headers=_as(w, who))


def download_version(w: World, who: str) -> httpx.Response:
    name, version = w.publish("write")
    return w.client.get(f"/databases/{name}/versions/{version}/archive", headers=_as(w, who))


def preview_version(w: World, who: str) -> httpx.Response:
    name, version = w.publish("write", name="previewed")
    return w.client.get(f"/databases/{name}/versions/{version}/preview.png", headers=_as(w, who))


def version_photo(w: World, who: str) -> httpx.Response:
    name, version = w.publish("write")
    return w.client.get(f"/databases/{name}/versions/{version}/images/a.png", headers=_as(w, who))


def top_view(w: World, who: str) -> httpx.Response:
    name, version = w.publish("write")
    return w.client.get(f"/databases/{name}/versions/{version}/top-view", headers=_as(w, who))


def delete_version(w: World, who: str) -> httpx.Response:
    name, version = w.publish("write")
    return w.client.delete(f"/databases/{name}/versions/{version}", headers=_as(w, who))


def delete_database(w: World, who: str) -> httpx.Response:
    name, _ = w.publish("write")
    return w.client.delete(f"/databases/{name}", headers=_as(w, who))


def localize(w: World, who: str) -> httpx.Response:
    name, _ = w.publish("write", name="localized")
    return w.client.post(
        "/localize",
        files={"image": ("query.jpg", w.tiny["photo"].read_bytes(), "image/jpeg")},
        data={"database": name},
        headers=_as(w, who),
    )


def create_evaluation(w: World, who: str) -> httpx.Response:
    name, version = w.publish("write")
    return w.client.post(
        "/evaluations",
        files={"archive": ("q.zip", photos_zip(w.tiny["photos_dir"]), "application/zip")},
        data={"versions": f"{name}:{version}"},
        headers=_as(w, who),
    )


def list_evaluations(w: World, who: str) -> httpx.Response:
    return w.client.get("/evaluations", headers=_as(w, who))


def get_evaluation(w: World, who: str) -> httpx.Response:
    return w.client.get(f"/evaluations/{w.job('write', 'evaluation')}", headers=_as(w, who))


def cancel_evaluation(w: World, who: str) -> httpx.Response:
    job_id = w.job("write", "evaluation")
    return w.client.post(f"/evaluations/{job_id}/cancel", headers=_as(w, who))


MATRIX: dict[str, tuple[Call, dict[str, int]]] = {
    "POST /datasets": (upload_dataset, _expect(read=403, write=201, other=201, admin=201)),
    "GET /datasets": (list_datasets, _expect(**OPEN)),
    "GET /datasets/{id}": (get_dataset, _expect(**OPEN)),
    "DELETE /datasets/{id}": (delete_dataset, _expect(read=403, write=204, other=403, admin=204)),
    # Publishing into a database that exists is for its owner (or an admin).
    "POST /reductions": (
        reduce_into_owners_database,
        _expect(read=403, write=202, other=403, admin=202),
    ),
    "GET /reductions": (list_reductions, _expect(**OPEN)),
    "GET /reductions/{id}": (get_reduction, _expect(**OPEN)),
    "POST /reductions/{id}/cancel": (
        cancel_reduction,
        _expect(read=403, write=202, other=403, admin=202),
    ),
    "GET /databases": (list_databases, _expect(**OPEN)),
    "GET /databases/{name}/versions": (list_versions, _expect(**OPEN)),
    "GET /databases/{name}/versions/{version}": (get_version, _expect(**OPEN)),
    "GET .../archive": (download_version, _expect(**OPEN)),
    "GET .../preview.png": (preview_version, _expect(**OPEN)),
    # Past the key check the tiny version answers for itself: its photos are not stored (no
    # source dataset, 404) and it has no 3D points (422); a refused key never gets that far.
    "GET .../images/{image}": (version_photo, _expect(read=404, write=404, other=404, admin=404)),
    "GET .../top-view": (top_view, _expect(read=422, write=422, other=422, admin=422)),
    "DELETE /databases/{name}/versions/{version}": (
        delete_version,
        _expect(read=403, write=204, other=403, admin=204),
    ),
    "DELETE /databases/{name}": (
        delete_database,
        _expect(read=403, write=204, other=403, admin=204),
    ),
    # Reading and localizing: any read key, whoever owns the database.
    "POST /localize": (localize, _expect(**OPEN)),
    "POST /evaluations": (create_evaluation, _expect(read=403, write=202, other=202, admin=202)),
    "GET /evaluations": (list_evaluations, _expect(**OPEN)),
    "GET /evaluations/{id}": (get_evaluation, _expect(**OPEN)),
    "POST /evaluations/{id}/cancel": (
        cancel_evaluation,
        _expect(read=403, write=202, other=403, admin=202),
    ),
}

BODIES: list[str] = []  # every response body of the matrix, for the secrecy test


def test_the_matrix_covers_every_operation_of_the_spec(world: World) -> None:
    spec = world.client.get("/openapi.json").json()
    operations = {
        (method.upper(), path)
        for path, item in spec["paths"].items()
        for method in item
        if path not in ("/healthz", "/readyz")
    }
    assert len(operations) == len(MATRIX) == 22


@pytest.mark.parametrize("operation", list(MATRIX))
def test_access(world: World, operation: str) -> None:
    call, expected = MATRIX[operation]
    got = {}
    for principal in PRINCIPALS:
        response = call(world, principal)
        got[principal] = response.status_code
        BODIES.append(response.text)
        if response.status_code in (401, 403):
            error = response.json()["error"]
            assert error["code"] == {401: "unauthorized", 403: "forbidden"}[response.status_code]
            assert error["message"], response.text
        if response.status_code == 401:
            assert response.headers["WWW-Authenticate"] == "Bearer"
    assert got == expected


def test_probes_stay_open(world: World) -> None:
    assert world.client.get("/healthz").status_code == 200
    assert world.client.get("/readyz").status_code == 200


def test_a_non_owner_publishes_into_a_new_database_and_owns_it(world: World) -> None:
    name = world.unique("fresh")
    response = world.client.post(
        "/reductions",
        json={"dataset_id": world.dataset("write"), "database": name, "kind": "keyframes"},
        headers=world.headers("other"),
    )
    assert response.status_code == 202, response.text
    with world.session() as session:
        from app.models import Job

        job = session.get(Job, response.json()["id"])
        assert job is not None and job.owner_key_id == world.key_ids["other"]


def test_a_key_revoked_in_another_process_fails_on_the_next_request(world: World) -> None:
    """Revocation is read from the database on every request: `slimloc keys revoke` in a
    separate process (no server involved) takes effect at once."""
    import subprocess
    import sys

    from app.services.keys import create_key
    from tests.backends import REPO_ROOT, settings_env

    with world.session() as session:
        row, token = create_key(session=session, scope="read", name="soon-revoked")
    headers = {"Authorization": f"Bearer {token}"}
    assert world.client.get("/databases", headers=headers).status_code == 200
    done = subprocess.run(
        [sys.executable, "-m", "app.cli", "keys", "revoke", row.id],
        cwd=REPO_ROOT,
        env=settings_env(world.settings),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert world.client.get("/databases", headers=headers).status_code == 401


def test_a_malformed_header_is_401_not_500(world: World) -> None:
    for value in ("Bearer", "Basic dXNlcjpwYXNz", "Bearer \u00e9t\u00e9", "Bearer " + "x" * 5000):
        response = world.client.get("/databases", headers={"Authorization": value.encode()})
        assert response.status_code == 401, (value[:20], response.text)


def test_the_key_never_appears_in_the_database_logs_or_error_bodies(
    world: World, caplog: pytest.LogCaptureFixture
) -> None:
    """After the matrix ran (and once more here, with every logger at DEBUG): no token in any
    response body, any log record, any column of any table, or the SQLite files."""
    caplog.set_level(logging.DEBUG)
    for principal in PRINCIPALS:
        for call in (list_datasets, delete_dataset, localize, cancel_reduction):
            BODIES.append(call(world, principal).text)
    tokens = [token for name, token in world.keys.items() if name != "bad"]
    assert BODIES and len(tokens) == 5
    logged = "\n".join(record.getMessage() for record in caplog.records)
    metadata = MetaData()
    with world.session() as session:
        metadata.reflect(bind=session.get_bind())
        rows = [
            repr(row) for table in metadata.sorted_tables for row in session.execute(select(table))
        ]
    assert len(rows) > 10
    url = world.settings.database_url
    files = b""
    if url.startswith("sqlite:///"):
        database = Path(url.removeprefix("sqlite:///"))
        for path in database.parent.glob(database.name + "*"):
            files += path.read_bytes()
        assert files
    for token in tokens:
        secret = token.removeprefix("slk_")
        assert all(secret not in body for body in BODIES)
        assert secret not in logged
        assert all(secret not in row for row in rows)
        assert secret.encode() not in files
