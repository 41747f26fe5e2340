"""Give every installed source file of slimloc a modification time derived from its content.

numba keys its cache of a kernel by the path, size and modification time of the kernel's source
file. pip writes the files at install time, so every image build would look like a new source
and compile the kernels again (about 40 s here), even after a change elsewhere. With the time a
function of the content, an unchanged kernel file keeps its cache key across builds (the
Dockerfile keeps the cache in a build-cache mount) and a changed one gets a new key and is
compiled again. The .pyc files are rewritten for the new times (Python checks them too).

    python docker/stamp_sources.py        # in the image build, after `pip install .`
"""

from __future__ import annotations

import compileall
import hashlib
import os
import sysconfig
from pathlib import Path

PACKAGES = ("app", "workers", "schemas", "migrations")
# A time in 2001..2033, never "now": a stamp says "this content", not "this build".
_EPOCH, _SPAN = 1_000_000_000, 1_000_000_000


def content_stamp(data: bytes) -> int:
    return _EPOCH + int.from_bytes(hashlib.sha256(data).digest()[:8], "big") % _SPAN


def stamp(root: Path) -> int:
    count = 0
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            when = content_stamp(path.read_bytes())
            os.utime(path, (when, when))
            count += 1
        compileall.compile_dir(root / package, quiet=1, force=True)
    return count


if __name__ == "__main__":
    site = Path(sysconfig.get_paths()["purelib"])
    print(f"stamped {stamp(site)} source files under {site}")
