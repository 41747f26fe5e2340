"""SQL engine, sessions and migrations.

The job table is the truth about every job, and on one machine the API and the worker
processes share one SQLite file. SQLite therefore runs in WAL mode, where readers never block the
writer nor each other, with a busy timeout (a writer waits for the lock instead of failing).
A session that may write starts its transactions with ``BEGIN IMMEDIATE``: a deferred
transaction that reads and then writes fails at once with SQLITE_BUSY when another process
committed in between, whatever the busy timeout. A session that only reads
(``session_factory(engine, read_only=True)``: the API's GET endpoints and /localize) starts a
deferred ``BEGIN``, which takes no write lock, so reads never wait behind writes. PostgreSQL
(scale-out) needs none of this: its readers never block.

Each engine's connection pool holds ``pool_size`` connections, plus ``POOL_OVERFLOW`` for
bursts; the API sizes it to its thread pool (``API_THREADS``), so every thread that runs a
request can hold a connection and none waits for one.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import threading
import time
import zlib
from collections.abc import Hashable, Iterator
from functools import lru_cache
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event, text
from sqlalchemy.engine import make_url
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session, sessionmaker

from app.config import get_settings

logger = logging.getLogger(__name__)

SQLITE_BUSY_TIMEOUT_S = 30.0
# How long migrate() keeps trying to reach a database server by default (DB_CONNECT_TIMEOUT_S),
# and its backoff between tries: doubling from the first delay up to the last.
DB_CONNECT_TIMEOUT_S = 60.0
_CONNECT_BACKOFF_S = (0.5, 5.0)
# Connections an engine opens beyond pool_size in a burst (start-up, probes, teardown overlap).
POOL_OVERFLOW = 10
# The execution option that marks a read-only engine (see the module docstring).
_READ_ONLY = "slimloc_read_only"


def is_sqlite(url: str) -> bool:
    return make_url(url).get_backend_name() == "sqlite"


def make_engine(url: str, *, pool_size: int = 5) -> Engine:
    """A new engine for ``url`` with ``pool_size`` pooled connections (plus ``POOL_OVERFLOW``);
    SQLite files get WAL, a busy timeout and BEGIN IMMEDIATE unless the session is read-only."""
    parsed = make_url(url)
    pool: dict[str, int] = {"pool_size": pool_size, "max_overflow": POOL_OVERFLOW}
    if parsed.get_backend_name() != "sqlite":
        return create_engine(url, pool_pre_ping=True, **pool)
    if parsed.database and parsed.database != ":memory:":
        Path(parsed.database).parent.mkdir(parents=True, exist_ok=True)
    else:
        pool = {}  # an in-memory database lives in one connection per thread: no pool to size
    engine = create_engine(
        url,
        connect_args={"timeout": SQLITE_BUSY_TIMEOUT_S, "check_same_thread": False},
        **pool,
    )

    @event.listens_for(engine, "connect")
    def _configure_sqlite(dbapi_connection, _record) -> None:  # type: ignore[no-untyped-def]
        # Let SQLAlchemy's "begin" event below open transactions, not the sqlite3 module.
        dbapi_connection.isolation_level = None
        cursor = dbapi_connection.cursor()
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute(f"PRAGMA busy_timeout={int(SQLITE_BUSY_TIMEOUT_S * 1000)}")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.execute("PRAGMA synchronous=NORMAL")
        cursor.close()

    @event.listens_for(engine, "begin")
    def _begin(connection) -> None:  # type: ignore[no-untyped-def]
        read_only = connection.get_execution_options().get(_READ_ONLY, False)
        connection.exec_driver_sql("BEGIN" if read_only else "BEGIN IMMEDIATE")

    return engine


@lru_cache(maxsize=16)
def get_engine(url: str) -> Engine:
    """The process-wide engine for ``url`` (one connection pool per process)."""
    return make_engine(url)


def session_factory(engine: Engine, *, read_only: bool = False) -> sessionmaker[Session]:
    """Sessions on ``engine``; ``read_only`` ones open deferred transactions on SQLite (no write
    lock: they never wait for a writer, and must not write)."""
    bind = engine.execution_options(**{_READ_ONLY: True}) if read_only else engine
    # expire_on_commit=False: rows stay readable after commit (a response is built from them).
    return sessionmaker(bind=bind, expire_on_commit=False)


def SessionLocal() -> Session:  # noqa: N802 -- named like the sessionmaker it stands for
    """A session on the configured database (``get_settings().database_url``)."""
    return session_factory(get_engine(get_settings().database_url))()


def get_session() -> Iterator[Session]:
    """FastAPI dependency: one session per request, closed afterwards."""
    session = SessionLocal()
    try:
        yield session
    finally:
        session.close()


class ChangeProbe:
    """A token of the database's committed state: equal tokens mean that nothing was committed
    in between, by any process (app.api.read_cache keys its responses on it).

    - SQLite: ``PRAGMA data_version`` of a connection of the probe's own, which never writes.
      SQLite changes it whenever another connection, of this process or another, has committed
      (https://sqlite.org/pragma.html#pragma_data_version); a connection's own commits do not
      change it, hence one that only reads.
    - PostgreSQL: the current snapshot (``pg_current_snapshot()``: xmin, xmax and the
      transactions in progress). What a statement sees is a function of its snapshot, and every
      commit changes it (the committed transaction leaves the in-progress list, or moves xmax);
      no trigger, and so no lock, on the write path.

    The token is read before the data it stands for: data read after it is as new or newer, so
    a response cached under a token is never older than the token says. After a lost
    connection the probe reconnects on its next call; its tokens then carry a new generation,
    so a data_version counted again from the start never matches an older token. ``None`` when
    the database cannot be reached, or is an in-memory SQLite database (one per connection, so
    a probe cannot see it): no token, no cache.
    """

    def __init__(self, url: str) -> None:
        parsed = make_url(url)
        self._sqlite = parsed.get_backend_name() == "sqlite"
        self._usable = not self._sqlite or parsed.database not in (None, "", ":memory:")
        self._query = (
            "PRAGMA data_version" if self._sqlite else "SELECT pg_current_snapshot()::text"
        )
        self._engine = make_engine(url, pool_size=1) if self._usable else None
        self._connection: Any = None
        self._generation = 0
        # One connection for the whole process: its calls come from many threads.
        self._lock = threading.Lock()

    def token(self) -> Hashable | None:
        if self._engine is None:
            return None
        with self._lock:
            try:
                if self._connection is None:
                    self._connection = self._engine.raw_connection()
                    self._generation += 1
                    if not self._sqlite:
                        # No transaction left open between calls (SQLite's connections are
                        # already in autocommit: make_engine).
                        self._connection.driver_connection.autocommit = True
                cursor = self._connection.cursor()
                try:
                    cursor.execute(self._query)
                    value = cursor.fetchone()[0]
                finally:
                    cursor.close()
            except self._engine.dialect.loaded_dbapi.ProgrammingError:
                # The query itself is refused (PostgreSQL before 13 has no
                # pg_current_snapshot): no token ever, rather than a failed query per request.
                logger.warning("no read cache: this database cannot be probed", exc_info=True)
                self._drop_connection()
                self._engine.dispose()
                self._engine = None
                return None
            except Exception:  # the database is down or the connection broke: no token now
                logger.debug("change probe failed", exc_info=True)
                self._drop_connection()
                return None
            return (self._generation, value)

    def _drop_connection(self) -> None:
        if self._connection is not None:
            with contextlib.suppress(Exception):
                self._connection.invalidate()
            self._connection = None

    def close(self) -> None:
        with self._lock:
            self._drop_connection()
            if self._engine is not None:
                self._engine.dispose()


def _alembic_config(url: str):  # type: ignore[no-untyped-def]
    from alembic.config import Config

    import migrations

    config = Config()
    config.set_main_option("script_location", str(Path(migrations.__file__).parent))
    config.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return config


@contextlib.contextmanager
def _sqlite_migration_lock(url: str) -> Iterator[None]:
    database = make_url(url).database
    if not database or database == ":memory:":
        yield
        return
    lock_path = Path(database).with_name(Path(database).name + ".migrate.lock")
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


class DatabaseUnreachableError(RuntimeError):
    """The database server did not accept a connection within the start-up timeout."""


def wait_for_database(engine: Engine, *, timeout_s: float) -> None:
    """Open one connection to ``engine``, retrying refused or failed connections with a bounded
    backoff (0.5 s doubling to 5 s) for up to ``timeout_s``: a service may start before its
    database server (compose, a reboot). Raises :class:`DatabaseUnreachableError` after that."""
    deadline = time.monotonic() + timeout_s
    delay, longest = _CONNECT_BACKOFF_S
    tries = 0
    while True:
        tries += 1
        try:
            with engine.connect():
                return
        except OperationalError as error:
            remaining = deadline - time.monotonic()
            where = engine.url.render_as_string(hide_password=True)
            reason = (str(error.orig).strip().splitlines() or [type(error.orig).__name__])[0]
            if remaining <= 0:
                raise DatabaseUnreachableError(
                    f"could not connect to the database {where} within {timeout_s:g} s "
                    f"(DB_CONNECT_TIMEOUT_S; {tries} tries): {reason}"
                ) from error
            wait = min(delay, remaining)
            logger.warning(
                "database %s not reachable (%s); retrying in %.1f s", where, reason, wait
            )
            time.sleep(wait)
            delay = min(delay * 2, longest)


def migrate(
    url: str, revision: str = "head", *, connect_timeout_s: float = DB_CONNECT_TIMEOUT_S
) -> None:
    """``alembic upgrade head`` on ``url``, safe when the API and workers start together.

    Concurrent callers are serialized (a PostgreSQL advisory lock; a file lock beside an SQLite
    file), so exactly one of them creates the tables and the others find them up to date. A
    database server is waited for up to ``connect_timeout_s`` (:func:`wait_for_database`).
    """
    from alembic import command

    config = _alembic_config(url)
    engine = make_engine(url)
    try:
        if not is_sqlite(url):  # a file needs no server to be up
            wait_for_database(engine, timeout_s=connect_timeout_s)
        if is_sqlite(url):
            with _sqlite_migration_lock(url), engine.begin() as connection:
                config.attributes["connection"] = connection
                command.upgrade(config, revision)
        else:
            lock_key = zlib.crc32(b"slimloc-migrations")
            with engine.begin() as connection:
                connection.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": lock_key})
                config.attributes["connection"] = connection
                command.upgrade(config, revision)
    finally:
        engine.dispose()


def current_revision(url: str) -> str | None:
    """The alembic revision the database is at (None before the first migration)."""
    from alembic.runtime.migration import MigrationContext

    engine = make_engine(url)
    try:
        with engine.connect() as connection:
            return MigrationContext.configure(connection).get_current_revision()
    finally:
        engine.dispose()
