"""First module the forkserver imports (workers.tasks.FORKSERVER_PRELOAD): it dies with its owner.

multiprocessing's forkserver exits by itself when the process that started it closes its end of
the forkserver's "alive" pipe, but only after an interpreter shutdown with OpenCV, pycolmap and
faiss loaded, which takes seconds on a busy machine. PR_SET_PDEATHSIG ends it at once. Only the
forkserver imports this module (it runs as ``python -c 'from multiprocessing.forkserver import
main; ...'``); anywhere else the import does nothing.
"""

from __future__ import annotations

import signal
import sys

from workers.lifeline import die_with_parent

if sys.argv[:1] == ["-c"] and "multiprocessing.forkserver" in sys.modules:
    die_with_parent(signal.SIGKILL)
