"""SIGTERM after a /localize: `slimloc serve` shuts down in order.

The first localization imports pycolmap, whose glog installed a native SIGTERM handler in the
server: the next SIGTERM printed "SIGTERM received", dumped a stack and killed the server
without its shutdown, leaving its worker processes running. The server here is a real
`slimloc serve` subprocess on the suite's indexed database (the API tests' session fixtures).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient

from tests.api.conftest import jpeg
from tests.backends import REPO_ROOT, settings_env

pytestmark = pytest.mark.slow


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _group_alive(pgid: int) -> bool:
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] not in ("Z", "X"):
            return True
    return False


def test_sigterm_after_a_localize_shuts_down_in_order(
    client: TestClient,
    shared_datasets: Path,
    reductions: dict[tuple[str, str], dict[str, Any]],
    tmp_path: Path,
) -> None:
    settings = client.app.state.settings  # type: ignore[attr-defined]
    version = reductions[("keyframes", "greedy")]["result"]["version"]
    port = _free_port()
    log = tmp_path / "serve.log"
    server = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers", "1"],
        cwd=REPO_ROOT,
        env=settings_env(settings),
        stdout=open(log, "wb"),  # noqa: SIM115 -- owned by the child
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        while True:
            assert server.poll() is None, log.read_text()
            try:
                if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert time.monotonic() < deadline, log.read_text()
            time.sleep(0.2)
        photo = jpeg(shared_datasets / "lund_door" / "images" / "DSC_0006.JPG", 1000)
        response = httpx.post(
            f"http://127.0.0.1:{port}/localize",
            files={"image": ("query.jpg", photo, "image/jpeg")},
            data={"database": "landmarks", "version": str(version)},
            headers={"Authorization": client.headers["Authorization"]},  # the fixture's admin key
            timeout=120,
        )
        assert response.status_code == 200, response.text
        assert response.json()["pose"] is not None  # pycolmap ran in the server

        os.kill(server.pid, signal.SIGTERM)
        # A clean stop: exit 0 and one line, not death by the signal uvicorn raises again.
        assert server.wait(30) == 0, log.read_text(errors="replace")[-3000:]
        text = log.read_text(errors="replace")
        assert "SIGTERM received" not in text, text[-3000:]
        assert "Traceback" not in text, text[-3000:]
        assert "Application shutdown complete" in text, text[-3000:]
        assert "slimloc serve: stopped (SIGTERM)" in text, text[-3000:]
        # The worker processes were stopped by the shutdown, not left behind.
        deadline = time.monotonic() + 2
        while _group_alive(server.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _group_alive(server.pid)
    finally:
        if server.poll() is None or _group_alive(server.pid):
            os.killpg(server.pid, signal.SIGKILL)
        server.wait(10)
