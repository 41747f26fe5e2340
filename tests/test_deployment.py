"""The image's healthchecks check what they claim (docker/smoke.sh runs them in containers; these
run the same commands here, against real processes, so they cannot drift from the code).

- The API check of the Dockerfile's HEALTHCHECK reaches a server started the way
  docker/compose.yaml starts the API (its command and environment), and fails without one.
- The compose worker check is ``python -m workers.health`` (tests/workers/test_worker_health.py
  shows it follows the worker processes).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from app.config import Settings
from tests.backends import FAST, REPO_ROOT, settings_env
from tests.faults import free_port


def _dockerfile_healthcheck() -> list[str]:
    dockerfile = (REPO_ROOT / "Dockerfile").read_text()
    match = re.search(r"^HEALTHCHECK .*?\\\n\s*CMD (\[.*\])$", dockerfile, re.MULTILINE)
    assert match, "no exec-form HEALTHCHECK CMD in the Dockerfile"
    return json.loads(match[1])


def _compose() -> dict:
    return yaml.safe_load((REPO_ROOT / "docker" / "compose.yaml").read_text())


def _healthcheck(env: dict[str, str]) -> subprocess.CompletedProcess:
    command = _dockerfile_healthcheck()
    assert command[0] == "python"
    return subprocess.run(
        [sys.executable, *command[1:]], env=env, capture_output=True, text=True, timeout=30
    )


def test_api_healthcheck_reaches_the_server_compose_starts(tmp_path: Path) -> None:
    api = _compose()["services"]["api"]
    # Where it listens comes from the environment the healthcheck process also gets.
    assert not {"--port", "--host"} & set(api["command"]), api["command"]
    port = free_port()
    env = {
        **settings_env(Settings(data_dir=tmp_path / "data", **FAST)),
        **{name: str(value) for name, value in api["environment"].items() if name == "PORT"},
    }
    assert env["PORT"] == "8000" and api["ports"][0].endswith(":8000")
    env["PORT"], env["HOST"] = str(port), "127.0.0.1"  # the container's 8000, free here

    assert _healthcheck(env).returncode != 0, "the check passed with no server"
    log = tmp_path / "serve.log"
    with open(log, "wb") as out:
        server = subprocess.Popen(
            [sys.executable, "-m", "app.cli", *api["command"][1:], "--workers", "0"],
            cwd=REPO_ROOT,
            env=env,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    try:
        # As the engine does: the check again until it passes (the server is starting).
        deadline = time.monotonic() + 60
        while (result := _healthcheck(env)).returncode != 0:
            assert server.poll() is None, log.read_text()
            assert time.monotonic() < deadline, f"{result.stderr}\n{log.read_text()}"
            time.sleep(0.5)
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(30)


def test_worker_healthcheck_is_the_heartbeat_check() -> None:
    assert _compose()["services"]["worker"]["healthcheck"]["test"] == "python -m workers.health"
