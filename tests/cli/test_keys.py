"""`slimloc keys create|list|revoke` on DATABASE_URL without a server, and `slimloc serve`:
the admin key printed once on a first start, and no AUTH=off on a public address."""

# ruff: noqa: F811 -- pytest fixtures imported from tests.backends are redefined as arguments

from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
from sqlalchemy import select

from app.config import Settings
from app.db import get_engine, session_factory
from app.models import ApiKey
from tests.backends import (  # noqa: F401
    FAST,
    REPO_ROOT,
    database_url,
    postgres_database,
    postgres_url,
    settings,
    settings_env,
)


def _slimloc(settings: Settings, *args: str, **env: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "app.cli", *args],
        cwd=REPO_ROOT,
        env={**settings_env(settings), **env},
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_create_list_revoke(settings: Settings) -> None:
    created = _slimloc(settings, "keys", "create", "--scope", "write", "--name", "mapper")
    assert created.returncode == 0, created.stderr
    key = json.loads(created.stdout)
    assert set(key) == {"id", "name", "scope", "key", "created_at"}
    assert key["scope"] == "write" and key["name"] == "mapper"
    assert re.fullmatch(r"slk_[A-Za-z0-9_-]{43}", key["key"])
    with session_factory(get_engine(settings.database_url))() as session:
        row = session.scalar(select(ApiKey).where(ApiKey.id == key["id"]))
        assert row is not None
        # Only the SHA-256 is stored.
        assert row.key_hash == hashlib.sha256(key["key"].encode()).hexdigest()

    listed = _slimloc(settings, "keys", "list")
    assert listed.returncode == 0, listed.stderr
    keys = json.loads(listed.stdout)
    assert [(k["id"], k["scope"], k["revoked_at"]) for k in keys] == [(key["id"], "write", None)]
    assert key["key"][4:] not in listed.stdout and row.key_hash not in listed.stdout

    revoked = _slimloc(settings, "keys", "revoke", key["id"])
    assert revoked.returncode == 0, revoked.stderr
    assert json.loads(revoked.stdout)["revoked_at"] is not None
    assert json.loads(_slimloc(settings, "keys", "list").stdout)[0]["revoked_at"] is not None


def test_bad_arguments_exit_2_naming_the_field(settings: Settings) -> None:
    scope = _slimloc(settings, "keys", "create", "--scope", "root", "--name", "x")
    assert scope.returncode == 2 and "--scope" in scope.stderr
    name = _slimloc(settings, "keys", "create", "--scope", "read", "--name", " ")
    assert name.returncode == 2 and "name" in name.stderr
    missing = _slimloc(settings, "keys", "revoke", "no-such-key")
    assert missing.returncode == 2 and "no API key with id 'no-such-key'" in missing.stderr


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _start(settings: Settings, port: int, log: Path) -> subprocess.Popen:
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers", "0"],
        cwd=REPO_ROOT,
        env=settings_env(settings),
        stdout=open(log, "wb"),  # noqa: SIM115 -- owned by the child
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60
    while True:
        assert process.poll() is None, log.read_text()
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                return process
        except httpx.HTTPError:
            pass
        assert time.monotonic() < deadline, log.read_text()
        time.sleep(0.2)


def _stop(process: subprocess.Popen) -> None:
    os.killpg(process.pid, signal.SIGTERM)
    process.wait(30)


def test_first_serve_prints_an_admin_key_once(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "data", **FAST)
    port = _free_port()
    base = f"http://127.0.0.1:{port}"
    first_log, second_log = tmp_path / "first.log", tmp_path / "second.log"
    server = _start(settings, port, first_log)
    try:
        keys = re.findall(r"slk_[A-Za-z0-9_-]{43}", first_log.read_text())
        assert len(keys) == 1, first_log.read_text()
        assert httpx.get(f"{base}/databases", timeout=5).status_code == 401
        authorized = {"Authorization": f"Bearer {keys[0]}"}
        assert httpx.get(f"{base}/databases", headers=authorized, timeout=5).status_code == 200
        # Admin scope: it may create keys' data anywhere; here, list datasets.
        assert httpx.get(f"{base}/datasets", headers=authorized, timeout=5).status_code == 200
    finally:
        _stop(server)
    server = _start(settings, port, second_log)
    try:
        assert "slk_" not in second_log.read_text()  # shown once, on the first start only
        assert httpx.get(f"{base}/databases", headers=authorized, timeout=5).status_code == 200
    finally:
        _stop(server)
    # The key went to the terminal once; the server's own log lines never carry it.
    later = second_log.read_text() + first_log.read_text().split(keys[0], 1)[1]
    assert keys[0] not in later


def test_auth_off_on_a_public_address_needs_insecure(settings: Settings) -> None:
    refused = _slimloc(settings, "serve", "--host", "0.0.0.0", AUTH="off")
    assert refused.returncode == 2
    assert "--host" in refused.stderr and "--insecure" in refused.stderr
