"""The API workflow of docker/smoke.sh against a running docker/compose.yaml topology.

Uploads the lund_door archive, SIGKILLs (and removes) the worker container running its indexing
job and waits for the other worker to recover it (a second attempt) and finish it, runs a
greedy and an ILP reduction, downloads the version's archive, localizes a photo. Every wait is
bounded; any failure exits 1 with one line saying what. Standard library only: it runs on the
host's python3.

    python3 docker/smoke_flow.py --engine podman --project slimloc-smoke --key KEY \\
        --archive lund_door.zip --photo ../shared/datasets/lund_door/images/DSC_0006.JPG
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import urllib.error
import urllib.request
import uuid
from datetime import datetime
from pathlib import Path
from typing import Any

FINISHED = {"succeeded", "failed", "cancelled"}


class SmokeError(Exception):
    pass


class Api:
    def __init__(self, base_url: str, key: str) -> None:
        self.base_url = base_url.rstrip("/")
        self.key = key

    def request(
        self,
        method: str,
        path: str,
        *,
        body: bytes | None = None,
        content_type: str | None = None,
        expect: int = 200,
        timeout: float = 60,
    ) -> bytes:
        headers = {"Authorization": f"Bearer {self.key}"}
        if content_type:
            headers["Content-Type"] = content_type
        request = urllib.request.Request(
            self.base_url + path, data=body, method=method, headers=headers
        )
        try:
            with urllib.request.urlopen(request, timeout=timeout) as response:
                status, payload = response.status, response.read()
        except urllib.error.HTTPError as error:
            status, payload = error.code, error.read()
        if status != expect:
            raise SmokeError(f"{method} {path}: {status} (expected {expect}): {payload[:500]!r}")
        return payload

    def json(self, method: str, path: str, data: Any = None, **kwargs: Any) -> Any:
        body = None if data is None else json.dumps(data).encode()
        content_type = None if data is None else "application/json"
        return json.loads(
            self.request(method, path, body=body, content_type=content_type, **kwargs)
        )

    def form(self, path: str, fields: dict[str, str], files: dict[str, Path], **kwargs: Any) -> Any:
        boundary = uuid.uuid4().hex
        parts = []
        for name, value in fields.items():
            parts.append(
                f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"\r\n\r\n'
                f"{value}\r\n".encode()
            )
        for name, path_ in files.items():
            header = (
                f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"; '
                f'filename="{path_.name}"\r\nContent-Type: application/octet-stream\r\n\r\n'
            )
            parts.append(header.encode() + path_.read_bytes() + b"\r\n")
        parts.append(f"--{boundary}--\r\n".encode())
        payload = self.request(
            "POST",
            path,
            body=b"".join(parts),
            content_type=f"multipart/form-data; boundary={boundary}",
            **kwargs,
        )
        return json.loads(payload)


class Topology:
    """The compose project's containers, through the engine's command line."""

    def __init__(self, engine: str, project: str) -> None:
        self.engine = engine
        self.project = project

    def run(self, *args: str, timeout: float = 60) -> str:
        result = subprocess.run(
            [self.engine, *args], capture_output=True, text=True, timeout=timeout
        )
        if result.returncode != 0:
            raise SmokeError(f"{self.engine} {' '.join(args)}: {result.stderr.strip()[:500]}")
        return result.stdout.strip()

    def containers(self, service: str) -> list[str]:
        names = self.run(
            "ps",
            "--filter",
            f"label=com.docker.compose.project={self.project}",
            "--format",
            "{{.Names}}",
        ).split()
        # docker compose names them project-service-N, podman-compose project_service_N.
        return sorted(n for n in names if n.replace("-", "_").split("_")[-2] == service)

    def hostname(self, container: str) -> str:
        return self.run("exec", container, "hostname")

    def job_row(self, job_id: str) -> dict[str, str]:
        [postgres] = self.containers("postgres")
        line = self.run(
            "exec",
            postgres,
            "psql",
            "-U",
            "slimloc",
            "-d",
            "slimloc",
            "-tA",
            "-F",
            "|",
            "-c",
            f"select status, coalesce(worker, ''), attempts from jobs where id = '{job_id}'",
        )
        status, worker, attempts = line.split("|")
        return {"status": status, "worker": worker, "attempts": attempts}


def poll(api: Api, path: str, timeout: float) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while True:
        body = api.json("GET", path)
        if body["status"] in FINISHED:
            if body["status"] != "succeeded":
                raise SmokeError(f"{path} ended {body['status']}: {body.get('error')}")
            return body
        if time.monotonic() > deadline:
            raise SmokeError(f"{path} not finished after {timeout:.0f} s: {body['status']}")
        time.sleep(1)


def step(name: str, started: float) -> None:
    print(f"smoke: {name} ({time.monotonic() - started:.1f} s)", flush=True)


def kill_worker_mid_job(topology: Topology, job_id: str, timeout: float) -> tuple[str, str]:
    """Remove (SIGKILL) the worker container running ``job_id``; returns (killed, survivor)."""
    workers = {topology.hostname(name): name for name in topology.containers("worker")}
    if len(workers) < 2:
        raise SmokeError(f"need two worker containers, found {sorted(workers.values())}")
    deadline = time.monotonic() + timeout
    while True:
        row = topology.job_row(job_id)
        host = row["worker"].split(":")[0]
        if row["status"] == "running" and host in workers:
            break
        if row["status"] in FINISHED:
            raise SmokeError(f"job {job_id} {row['status']} before a worker could be killed")
        if time.monotonic() > deadline:
            raise SmokeError(f"job {job_id} not running on a worker after {timeout:.0f} s: {row}")
        time.sleep(0.5)
    killed = workers.pop(host)
    # SIGKILL: no graceful hand-back (a SIGTERM would release the job at once). Then removed,
    # so its restart policy does not bring it back: the other worker must recover the job.
    topology.run("kill", "--signal", "KILL", killed)
    topology.run("rm", "-f", *(["-t", "0"] if topology.engine == "podman" else []), killed)
    [survivor] = workers.values()
    print(f"smoke: killed {killed} (worker {row['worker']}) mid-job", flush=True)
    return killed, survivor


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--engine", required=True)
    parser.add_argument("--project", required=True)
    parser.add_argument("--url", default="http://127.0.0.1:8000")
    parser.add_argument("--key", required=True)
    parser.add_argument("--archive", type=Path, required=True)
    parser.add_argument("--photo", type=Path, required=True)
    parser.add_argument("--timeout", type=float, default=300, help="seconds per wait")
    args = parser.parse_args()
    api = Api(args.url, args.key)
    topology = Topology(args.engine, args.project)
    try:
        started = time.monotonic()
        dataset = api.form(
            "/datasets",
            {"name": "smoke", "vocab_size": "256"},
            {"archive": args.archive},
            expect=201,
            timeout=args.timeout,
        )
        step(f"uploaded dataset {dataset['id']} (job {dataset['job_id']})", started)

        killed, survivor = kill_worker_mid_job(topology, dataset["job_id"], args.timeout)
        indexed = poll(api, f"/datasets/{dataset['id']}", args.timeout)
        row = topology.job_row(dataset["job_id"])
        survivor_host = topology.hostname(survivor)
        if not row["worker"].startswith(survivor_host + ":"):
            raise SmokeError(f"indexing finished by {row['worker']!r}, not by {survivor}")
        if int(row["attempts"]) < 2:
            raise SmokeError(f"indexing took {row['attempts']} attempt: it was not recovered")
        step(
            f"indexed by {survivor} after {killed} was killed: {indexed['images']} images, "
            f"{indexed['points']} points, attempts {row['attempts']}",
            started,
        )

        versions = {}
        for method in ("greedy", "ilp"):
            started = time.monotonic()
            job = api.json(
                "POST",
                "/reductions",
                {
                    "dataset_id": dataset["id"],
                    "database": "smoke",
                    "kind": "both",
                    "method": method,
                    "params": {"cover_number": 1, "min_points": 100, "time_limit": 30},
                },
                expect=202,
            )
            done = poll(api, f"/reductions/{job['id']}", args.timeout)
            versions[method] = done["result"]["version"]
            statistics = done["result"].get("statistics", {})
            ran = datetime.fromisoformat(done["finished_at"]) - datetime.fromisoformat(
                done["started_at"]
            )
            step(
                f"{method} reduction -> version {versions[method]} (the job ran "
                f"{ran.total_seconds():.2f} s on its worker): "
                f"{json.dumps(statistics.get('after'))}",
                started,
            )

        started = time.monotonic()
        archive = api.request(
            "GET", f"/databases/smoke/versions/{versions['ilp']}/archive", timeout=120
        )
        if archive[:2] != b"\x1f\x8b":
            raise SmokeError("the version archive is not gzip")
        answer = api.form(
            "/localize",
            {"database": "smoke", "version": str(versions["ilp"])},
            {"image": args.photo},
            timeout=args.timeout,
        )
        if answer.get("location") != "lund_door":
            raise SmokeError(f"localize answered {json.dumps(answer)[:500]}")
        inliers = (answer.get("match") or {}).get("inliers")
        step(
            f"localized {args.photo.name}: {answer['location']}, {inliers} inliers, "
            f"pose {'yes' if answer.get('pose') else 'no'}, "
            f"timing_ms {json.dumps(answer.get('timing_ms'))}",
            started,
        )
    except (SmokeError, OSError, subprocess.SubprocessError, LookupError, ValueError) as error:
        print(f"smoke: FAILED: {error}", file=sys.stderr, flush=True)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
