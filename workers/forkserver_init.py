"""What the forkserver of a worker imports and does before it forks any process
(workers.tasks.FORKSERVER_PRELOAD): every worker and job process forked from it starts with it.

- It dies with its owner. multiprocessing's forkserver exits by itself when the process that
  started it closes its end of the forkserver's "alive" pipe, but only after an interpreter
  shutdown with OpenCV, pycolmap and faiss loaded, which takes seconds on a busy machine;
  PR_SET_PDEATHSIG ends it at once.
- It imports the cores (OpenCV, pycolmap, faiss: seconds per process otherwise). pycolmap
  among them: its glog installs a native SIGTERM handler when imported, and each process sets
  its own SIGTERM handling after it starts, so none installs another one later.
- It compiles or loads the numba kernels (app.core.warmup), so no job compiles them.

Only the forkserver imports this module (it runs as ``python -c 'from multiprocessing.forkserver
import main; ...'``); anywhere else the import does nothing but import.
"""

from __future__ import annotations

import logging
import signal
import sys

from workers.lifeline import die_with_parent

if sys.argv[:1] == ["-c"] and "multiprocessing.forkserver" in sys.modules:
    die_with_parent(signal.SIGKILL)
    # A Ctrl-C or a service manager's SIGTERM reaches the whole process group: the forkserver
    # must neither die half-way through its imports (its owner's start-up would fail with a
    # trace) nor run glog's handler (a stack dump). It ends with its owner (above, and its
    # "alive" pipe); every process forked from it sets its own handling. It was started with
    # both signals blocked (workers.tasks.forkserver_context): unblocked once they are ignored.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import pycolmap  # noqa: F401

    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # after glog installed its handler
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})

    import app.core.database  # noqa: F401
    import app.core.reduce  # noqa: F401
    import workers.queue  # noqa: F401
    import workers.tasks  # noqa: F401

    try:
        from app.core.warmup import warm_up_kernels

        warm_up_kernels()
    except Exception:  # a job would compile the kernels itself: slower, not wrong
        logging.getLogger(__name__).exception("warming up the numba kernels failed")
