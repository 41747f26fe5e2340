"""POST /localize: one photo against a published database version.

Opening a database (vocabulary, inverted file, descriptors, model) costs far more than a query,
so the opened :class:`~app.core.localize.Localizer` of each (name, version, checksum,
verification preset) stays in a small LRU cache. Versions are immutable, so a cached localizer
can never be stale; the checksum is in the key because a deleted version's number is taken again
by the next publish.
"""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any

from sqlalchemy.orm import Session

from app.config import Settings
from app.core.errors import InputError
from app.services.databases import get_version

LOCALIZER_CACHE_SIZE = 4


class LocalizerCache:
    """At most ``size`` opened localizers, least recently used evicted first (thread-safe).

    ``slots`` bounds the queries computed at once (one per core by default): a query is
    CPU-bound, so more at a time only slows every one of them and starves the API's other
    requests; the rest wait their turn.
    """

    def __init__(self, size: int = LOCALIZER_CACHE_SIZE, slots: int | None = None) -> None:
        self.size = size
        self._entries: OrderedDict[tuple[str, int, str], Any] = OrderedDict()
        self._lock = threading.Lock()
        self.slots = threading.BoundedSemaphore(slots or os.cpu_count() or 1)

    def get(
        self, name: str, version: int, path: Path, checksum: str = "", verification: str = "default"
    ) -> Any:
        key = (name, version, checksum, verification)
        with self._lock:
            if key in self._entries:
                self._entries.move_to_end(key)
                return self._entries[key]
            # Opened under the lock: two first queries of one version open it once.
            from app.core.database import LocalizationDatabase
            from app.core.localize import LocalizeConfig, Localizer

            config = LocalizeConfig.preset(verification)
            localizer = Localizer(LocalizationDatabase.open(path), config)
            self._entries[key] = localizer
            while len(self._entries) > self.size:
                self._entries.popitem(last=False)
            return localizer

    def __len__(self) -> int:
        return len(self._entries)


def localize_photo(
    *,
    session: Session,
    settings: Settings,
    cache: LocalizerCache,
    database: str,
    version: int | None,
    image: bytes,
    filename: str,
    verification: str = "default",
    inlier_keypoints: bool = False,
) -> dict[str, Any]:
    """The answer of ``slimloc localize`` for ``image``, plus ``database`` and ``version``.
    ``verification``: the preset of :meth:`app.core.localize.LocalizeConfig.preset`."""
    from app.core.features import decode_gray
    from app.core.localize import PRESETS

    if verification not in PRESETS:
        raise InputError(
            f"must be one of {', '.join(PRESETS)}, not {verification!r}", field="verification"
        )
    row = get_version(session=session, name=database, version=version, name_field="database")
    # End the read transaction before the long part: its connection goes back to the pool for
    # other requests (and an SQLite WAL reader held open would hold back checkpoints).
    session.commit()
    if not image:
        raise InputError("the uploaded image is empty", field="image")
    try:
        # The header is checked against the pixel limit before any pixel is decoded; a
        # truncated or corrupt photo fails here with a clear message.
        decode_gray(image, max_pixels=settings.max_image_pixels, name=filename, reduce_to=64)
    except InputError as error:
        raise InputError(error.message, field="image", code=error.code) from error
    with cache.slots:
        localizer = cache.get(row.name, row.version, Path(row.path), row.checksum, verification)
        answer = localizer.localize(image, name=filename, inlier_keypoints=inlier_keypoints)
    return {**answer, "database": row.name, "version": row.version}


def version_top_view(
    *, session: Session, cache: LocalizerCache, database: str, version: int, place: str | None
) -> dict[str, Any]:
    """:func:`app.core.plots.place_top_view` of a published version (opened once, through the
    localizer cache that ``POST /localize`` fills), plus ``database`` and ``version``."""
    from app.core.plots import place_top_view

    row = get_version(session=session, name=database, version=version)
    session.commit()
    localizer = cache.get(row.name, row.version, Path(row.path), row.checksum)
    return {
        **place_top_view(localizer.database, place),
        "database": row.name,
        "version": row.version,
    }
