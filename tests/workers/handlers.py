"""Job kinds that need no cores, to test the job machinery with real worker processes.

Worker processes import this module through ``JOB_HANDLER_MODULES=["tests.workers.handlers"]``.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

from app.core.errors import InputError
from workers.tasks import JobCancelled, JobContext, _finalize_reduction, register_job_kind


def _mark(marker: Path) -> None:
    """Write this process's pid to ``marker`` atomically: a test that waits for the file to
    exist reads the whole pid (write_text would let it see an empty file first)."""
    partial = marker.with_name(marker.name + ".partial")
    partial.write_text(str(os.getpid()))
    os.replace(partial, marker)


def sleep_job(ctx: JobContext) -> dict[str, Any]:
    """Sleep ``seconds`` in small steps, reporting progress, stopping on cancel.

    With ``marker``, first create that file (tests wait for it to know the job is running).
    """
    seconds = float(ctx.params.get("seconds", 0.2))
    if ctx.params.get("marker"):
        _mark(Path(ctx.params["marker"]))
    steps = max(int(seconds / 0.05), 1)
    for step in range(steps):
        if ctx.should_stop():
            raise JobCancelled("stopped by request")
        time.sleep(seconds / steps)
        ctx.progress((step + 1) / steps, f"sleeping {step + 1}/{steps}")
    return {"slept": seconds, "pid": os.getpid()}


def crash_job(ctx: JobContext) -> dict[str, Any]:
    """Die the way a native crash does (SIGSEGV), without a Python exception."""
    faulthandler.disable()  # pytest's traceback dump, inherited through fork, is noise here
    os.kill(os.getpid(), signal.SIGSEGV)
    time.sleep(10)
    return {}


def stubborn_job(ctx: JobContext) -> dict[str, Any]:
    """Ignore should_stop (like C code that never polls): only a kill stops it."""
    if ctx.params.get("marker"):
        _mark(Path(ctx.params["marker"]))
    deadline = time.monotonic() + float(ctx.params.get("seconds", 60))
    while time.monotonic() < deadline:
        time.sleep(0.05)
    return {"finished": True}


def invalid_job(ctx: JobContext) -> dict[str, Any]:
    raise InputError("threshold must be positive", field="params.threshold")


def file_input_job(ctx: JobContext) -> dict[str, Any]:
    """Fail the way a core that reads a file does: an InputError whose field is the file."""
    raise InputError(
        "no edges: every similarity is zero", field=f"{ctx.work_dir}/datasets/1f/graph.npz"
    )


def broken_job(ctx: JobContext) -> dict[str, Any]:
    """Fail the way a bug does: an unexpected exception whose text names server files."""
    raise FileNotFoundError(
        2, "No such file or directory", f"{ctx.work_dir}/artifacts/datasets/1f/graph.npz"
    )


def publish_job(ctx: JobContext) -> dict[str, Any]:
    """Write a small database directory; publish it through the reduction finalizer.

    ``remount_read_only``: remount the storage read-only before returning.
    ``barrier``: a directory; each job drops a file there and waits until ``parties`` files
    exist, so concurrent jobs reach the publish step together.
    """
    output = ctx.work_dir / "database"
    output.mkdir()
    payload = str(ctx.params.get("payload", ctx.job_id))
    for index in range(int(ctx.params.get("files", 5))):
        (output / f"part-{index}.bin").write_bytes((payload * 1000).encode())
    if ctx.params.get("remount_read_only"):
        # The storage turns read-only between the computation and the publish (a test runs
        # this worker in a private mount namespace with a tmpfs over the storage folder).
        subprocess.run(["mount", "-o", "remount,ro", str(ctx.storage_root)], check=True)
    barrier = ctx.params.get("barrier")
    if barrier:
        Path(barrier, ctx.job_id).touch()
        deadline = time.monotonic() + 30
        while len(os.listdir(barrier)) < int(ctx.params["parties"]):
            if time.monotonic() > deadline:
                raise RuntimeError("barrier timeout")
            time.sleep(0.01)
    return {"output": str(output), "statistics": {"payload": payload}}


register_job_kind("test.sleep", sleep_job)
register_job_kind("test.crash", crash_job)
register_job_kind("test.stubborn", stubborn_job)
register_job_kind("test.invalid", invalid_job)
register_job_kind("test.broken", broken_job)
register_job_kind("test.file_input", file_input_job)
register_job_kind("test.publish", publish_job, finalize=_finalize_reduction)
