"""Processes that die with their parent: no worker or job outlives what started it.

Two mechanisms, because a process's parent is not always the process that owns it:

- :func:`die_with_parent` -- ``prctl(PR_SET_PDEATHSIG)``: the kernel signals this process when
  its parent dies (SIGKILL included). Used where the owner is the parent: a job process forked
  by its supervisor, a dramatiq consumer process forked by ``slimloc worker``.
- :class:`Lifeline` -- a pipe whose write end only the owner holds; the other process watches
  the read end and sees EOF when the owner is gone, however it died. Used where the parent is
  a forkserver (the embedded workers of ``slimloc serve``, the job processes of a dramatiq
  consumer). A child that inherits the write end too (fork) must close it first
  (:meth:`Lifeline.watch` does), or it would keep its own pipe open and never see EOF.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import os
import signal
import sys
import threading
from collections.abc import Callable
from typing import Any

logger = logging.getLogger(__name__)

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(sig: int = signal.SIGKILL, *, parent_pid: int | None = None) -> bool:
    """Have the kernel send ``sig`` to this process when its parent exits (Linux).

    ``parent_pid``: the parent this process was started by; if it already died before this
    call (the process was reparented), ``sig`` is raised at once. Returns False where the
    platform has no PR_SET_PDEATHSIG.
    """
    if not sys.platform.startswith("linux"):
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:
        error = ctypes.get_errno()
        raise OSError(error, f"prctl(PR_SET_PDEATHSIG): {os.strerror(error)}")
    if parent_pid is not None and os.getppid() != parent_pid:
        os.kill(os.getpid(), sig)
    return True


class Lifeline:
    """A pipe from an owner process to the processes that must not outlive it.

    The owner creates it, passes it (pickled, or inherited through fork) to each child, and
    keeps it open for as long as the children may live; closing it (or dying) tells them to go.
    """

    def __init__(self, context: Any) -> None:
        self._recv, self._send = context.Pipe(duplex=False)

    def close(self) -> None:
        """The owner lets go: every watching child sees EOF."""
        self._send.close()

    def watch(self, on_lost: Callable[[], None], *, exit_after_s: float) -> None:
        """In the child: when the owner is gone, call ``on_lost`` (a graceful stop), then end
        the process ``exit_after_s`` later if it is still running."""
        self._send.close()  # inherited through fork: only the owner may hold the write end
        receiver = self._recv

        def wait_for_eof() -> None:
            with contextlib.suppress(EOFError, OSError):
                while True:
                    receiver.recv()
            logger.warning("pid %s: its owner is gone; stopping", os.getpid())
            try:
                on_lost()
            finally:
                deadline = threading.Timer(exit_after_s, os._exit, args=(3,))
                deadline.daemon = True
                deadline.start()

        threading.Thread(target=wait_for_eof, name="lifeline", daemon=True).start()
