"""What authentication costs per request: `GET /databases` and `POST /localize` on two live
servers on 127.0.0.1 that share one SQLite database, one with `AUTH=off` and one with
`AUTH=required` (the key looked up in the database on every request).

Requests go to the two servers in alternation (off, required, off, required, ...) over kept-alive
connections, so a noisy spell of this shared machine falls on both sides; the table gives the
median and the 90th percentile per request of each side, the difference of the medians and the
median of the paired differences. A query takes ~100x longer than the key lookup, so its
difference drowns in the machine's noise; the last row therefore times the check itself in
process (what the `AUTH=required` dependency does per request: a session, the indexed SELECT of
the key's hash, the session closed), best of 7 rounds. The target (issue 13) is <= 2 ms per
request. The database localized against is the synthetic box
scene of the tests (three renderings, indexed here in a few seconds), or `--database DIR`.

    python bench/auth_overhead.py [--requests 300] [--database DIR]
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_ROOT))

import httpx  # noqa: E402

from app.config import Settings  # noqa: E402


def machine() -> str:
    cpu = "unknown CPU"
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
    return f"{os.cpu_count()} x {cpu}"


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _serve(data_dir: Path, auth: str, log: Path) -> tuple[subprocess.Popen, str]:
    port = _free_port()
    env = {**os.environ, "DATA_DIR": str(data_dir), "AUTH": auth, "PYTHONPATH": str(REPO_ROOT)}
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers", "0"],
        cwd=REPO_ROOT,
        env=env,
        stdout=open(log, "wb"),  # noqa: SIM115 -- owned by the child
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while True:
        if process.poll() is not None:
            raise RuntimeError(log.read_text())
        try:
            if httpx.get(f"{base}/healthz", timeout=1).status_code == 200:
                return process, base
        except httpx.HTTPError:
            pass
        if time.monotonic() > deadline:
            raise RuntimeError(f"server did not start: {log.read_text()}")
        time.sleep(0.2)


def _prepare(data_dir: Path, database: Path | None) -> tuple[str, bytes]:
    """Migrate, create a key, publish the database as `bench` v1; returns (key, query photo)."""
    from app.db import get_engine, migrate, session_factory
    from app.services.keys import create_key
    from app.store import ArtifactStore

    settings = Settings(data_dir=data_dir)
    migrate(settings.database_url)
    if database is None:
        from tests.api.access import build_tiny_database

        tiny = build_tiny_database(data_dir / "tiny")
        database, photo = tiny["database"], tiny["photo"].read_bytes()
    else:
        photo = next(p for p in sorted(database.rglob("*.jpg"))).read_bytes()
    store = ArtifactStore(settings.artifacts_dir)
    staging = store.staging_dir()
    shutil.copytree(database, staging, dirs_exist_ok=True)
    with session_factory(get_engine(settings.database_url))() as session:
        _, token = create_key(session=session, scope="read", name="bench")
        store.publish_version(session=session, name="bench", staging=staging, manifest={})
    return token, photo


def _measure(clients: dict[str, httpx.Client], call, requests: int) -> dict[str, list[float]]:  # type: ignore[no-untyped-def]
    times: dict[str, list[float]] = {name: [] for name in clients}
    for client in clients.values():  # warm-up: connections, the localizer cache
        for _ in range(5):
            call(client)
    for _ in range(requests):
        for name, client in clients.items():
            started = time.perf_counter()
            response = call(client)
            times[name].append(time.perf_counter() - started)
            assert response.status_code == 200, response.text
    return times


def _key_check_seconds(data_dir: Path, token: str) -> float:
    """Per-call seconds of what the AUTH=required dependency does (app/api/auth.py)."""
    from app.db import make_engine, session_factory
    from app.services.keys import authenticate
    from bench.timing import interleaved_best_of

    engine = make_engine(Settings(data_dir=data_dir).database_url)
    make_session = session_factory(engine)

    def check() -> object:
        with make_session() as session:
            caller = authenticate(session=session, token=token)
        assert caller is not None
        return caller

    try:
        return interleaved_best_of({"check": check}, repeats=7)["check"].wall
    finally:
        engine.dispose()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--requests", type=int, default=300, help="requests per side and operation")
    parser.add_argument("--database", type=Path, help="a localization database directory")
    args = parser.parse_args(argv)

    data_dir = Path(tempfile.mkdtemp(prefix="slimloc-auth-bench-"))
    servers = []
    try:
        token, photo = _prepare(data_dir, args.database)
        off, off_url = _serve(data_dir, "off", data_dir / "off.log")
        servers.append(off)
        required, required_url = _serve(data_dir, "required", data_dir / "required.log")
        servers.append(required)
        clients = {
            "AUTH=off": httpx.Client(base_url=off_url, timeout=60),
            "AUTH=required": httpx.Client(
                base_url=required_url, timeout=60, headers={"Authorization": f"Bearer {token}"}
            ),
        }
        operations = {
            "GET /databases": lambda client: client.get("/databases"),
            "POST /localize": lambda client: client.post(
                "/localize",
                files={"image": ("query.jpg", photo, "image/jpeg")},
                data={"database": "bench"},
            ),
        }
        import fastapi
        import sqlalchemy

        print(
            f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; machine: {machine()}; "
            f"Python {platform.python_version()}, FastAPI {fastapi.__version__}, SQLAlchemy "
            f"{sqlalchemy.__version__}; SQLite (embedded default), uvicorn on 127.0.0.1, "
            f"{args.requests} requests per side, alternating"
        )
        print()
        print(
            "| operation | AUTH=off median / p90 (ms) | AUTH=required median / p90 (ms) | "
            "overhead (ms): medians, paired | ratio |"
        )
        print("|---|---|---|---|---|")
        for label, call in operations.items():
            times = _measure(clients, call, args.requests)

            def stats(values: list[float]) -> tuple[float, float]:
                ordered = sorted(values)
                return statistics.median(ordered) * 1e3, ordered[int(0.9 * len(ordered))] * 1e3

            off_median, off_p90 = stats(times["AUTH=off"])
            on_median, on_p90 = stats(times["AUTH=required"])
            paired = statistics.median(
                (on - off) * 1e3
                for on, off in zip(times["AUTH=required"], times["AUTH=off"], strict=True)
            )
            print(
                f"| {label} | {off_median:.2f} / {off_p90:.2f} | {on_median:.2f} / {on_p90:.2f} "
                f"| {on_median - off_median:+.2f}, {paired:+.2f} | {on_median / off_median:.3f} |"
            )
        for client in clients.values():
            client.close()
        check = _key_check_seconds(data_dir, token)
        print(f"| the key check alone, in process | | | {check * 1e3:.3f} | |")
    finally:
        for server in servers:
            os.killpg(server.pid, 15)
            server.wait(30)
        shutil.rmtree(data_dir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
