"""Files appear whole or not at all: write to a temporary sibling, fsync, rename."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO


@contextmanager
def atomic_file(path: Path, *, suffix: str = "") -> Iterator[BinaryIO]:
    """A binary stream that becomes ``path`` only when the ``with`` block succeeds.

    The temporary file lives in the destination folder, so the final ``os.replace`` is a rename
    within one file system (atomic on POSIX); on any error it is removed and ``path`` is left as
    it was. ``suffix`` keeps an extension some writers insist on (``np.savez`` adds ``.npz``).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` so a reader never sees a half-written file."""
    with atomic_file(path) as stream:
        stream.write(text.encode("utf-8"))
    return Path(path)
