"""While its database is down the API answers 503 ``database_unavailable`` (with Retry-After),
not 500, and serves again once the database is back; /readyz reports a full disk as not ready.

The outage is real: the app reaches PostgreSQL through a TCP relay owned by the test, which is
switched off (every connection cut, new ones refused) and on again. The shared server itself
is never touched.
"""

from __future__ import annotations

import contextlib
import select
import socket
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy.engine import make_url

from app.main import create_app
from app.services.keys import KEY_PREFIX
from tests.api.conftest import admin_client, make_settings
from tests.backends import PG_HOST, PG_PORT, postgres_database, postgres_url  # noqa: F401 -- fixtures


class Relay:
    """Forwards 127.0.0.1:``port`` to PostgreSQL while on; off cuts every connection and
    closes the listening socket (clients get ECONNREFUSED)."""

    def __init__(self) -> None:
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            self.port = probe.getsockname()[1]
        self._sockets: list[socket.socket] = []
        self._lock = threading.Lock()
        self._listener: socket.socket | None = None

    def on(self) -> None:
        listener = socket.socket()
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind(("127.0.0.1", self.port))
        listener.listen(64)
        self._listener = listener
        threading.Thread(target=self._accept, args=(listener,), daemon=True).start()

    def off(self) -> None:
        assert self._listener is not None
        # shutdown() first: close() alone leaves a socket that a thread blocks on in accept()
        # listening (Linux).
        with contextlib.suppress(OSError):
            self._listener.shutdown(socket.SHUT_RDWR)
        self._listener.close()
        with self._lock:
            for sock in self._sockets:
                with contextlib.suppress(OSError):
                    sock.shutdown(socket.SHUT_RDWR)
                sock.close()
            self._sockets.clear()

    def _accept(self, listener: socket.socket) -> None:
        while True:
            try:
                client, _ = listener.accept()
            except OSError:
                return
            upstream = socket.create_connection((PG_HOST, PG_PORT))
            with self._lock:
                self._sockets += [client, upstream]
            threading.Thread(target=self._pump, args=(client, upstream), daemon=True).start()

    @staticmethod
    def _pump(a: socket.socket, b: socket.socket) -> None:
        try:
            while True:
                readable, _, _ = select.select([a, b], [], [], 1.0)
                for source in readable:
                    data = source.recv(65536)
                    if not data:
                        return
                    (b if source is a else a).sendall(data)
        except (OSError, ValueError):
            return


@pytest.fixture
def relay() -> Iterator[Relay]:
    relay = Relay()
    relay.on()
    yield relay
    with contextlib.suppress(Exception):
        relay.off()


def _assert_database_unavailable(response) -> None:  # type: ignore[no-untyped-def]
    assert response.status_code == 503, response.text
    assert response.json()["error"]["code"] == "database_unavailable"
    assert int(response.headers["retry-after"]) > 0
    # The driver's message (host, port, file) stays in the log.
    assert "127.0.0.1" not in response.text and "psycopg" not in response.text


@pytest.mark.postgres
def test_database_down_is_503_and_back_is_200(
    relay: Relay,
    postgres_url: str,  # noqa: F811 -- the fixture
    tmp_path: Path,
) -> None:
    url = make_url(postgres_url).set(host="127.0.0.1", port=relay.port)
    settings = make_settings(tmp_path, url.render_as_string(hide_password=False), workers=0)
    with admin_client(settings) as client:
        assert client.get("/reductions").status_code == 200
        relay.off()
        for method, path, body in [
            ("GET", "/reductions", None),
            ("GET", "/databases", None),
            ("GET", "/datasets/some-id", None),
            ("POST", "/reductions", {"dataset_id": "d", "database": "x", "kind": "keyframes"}),
        ]:
            _assert_database_unavailable(client.request(method, path, json=body))
        ready = client.get("/readyz")
        assert ready.status_code == 503 and not ready.json()["checks"]["database"]["ok"]
        assert client.get("/healthz").status_code == 200
        relay.on()
        assert client.get("/reductions").status_code == 200
        assert client.get("/readyz").json()["checks"]["database"]["ok"]


def test_unreachable_database_is_503_not_500(tmp_path: Path) -> None:
    settings = make_settings(tmp_path, "postgresql+psycopg://127.0.0.1:1/nothing", workers=0)
    # No lifespan (no `with`): start-up would stop at the migration.
    client = TestClient(create_app(settings), raise_server_exceptions=False)
    # A key the API has to look up: the key check itself meets the unreachable database.
    client.headers["Authorization"] = f"Bearer {KEY_PREFIX}{'0' * 40}"
    _assert_database_unavailable(client.get("/databases"))
    _assert_database_unavailable(client.get("/evaluations", params={"status": "queued"}))


def test_readyz_reports_free_space_below_the_threshold(tmp_path: Path) -> None:
    database = f"sqlite:///{tmp_path / 'slimloc.db'}"
    with TestClient(create_app(make_settings(tmp_path, database, workers=0))) as client:
        ready = client.get("/readyz")
        assert ready.status_code == 200, ready.text
        assert "MiB free" in ready.json()["checks"]["storage"]["detail"]
    # More free space asked for than any disk has: not ready, and the check says why.
    full = make_settings(tmp_path, database, workers=0, min_free_bytes=2**62)
    with TestClient(create_app(full)) as client:
        ready = client.get("/readyz")
        assert ready.status_code == 503, ready.text
        storage = ready.json()["checks"]["storage"]
        assert not storage["ok"] and "MIN_FREE_BYTES" in storage["detail"]
