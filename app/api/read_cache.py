"""Answers of the read endpoints, kept in memory while the database does not change (issue 12).

A ``GET`` of one of :data:`CACHED_OPERATIONS` is answered from memory when the same path, query
string and ``Authorization`` header were answered 200 at the same database state, as
:class:`app.db.ChangeProbe` tells it. Those endpoints build their answer from the database
alone (no clock, no files, no settings that change while the process runs), so the kept answer
is byte for byte the one the endpoint would build now, key check included: the keys table is
part of that state, so the first request after a key is revoked misses and is refused. A
client that wrote something (a POST, a worker finishing a job, ``slimloc keys revoke``) and then
reads is answered after that commit, at a newer state: it never reads what was there before.

Why: on 2 cores one API process spends 4-10 ms of CPU building such an answer (the key
lookup, the ORM rows, pydantic, JSON), 200 closed-loop readers need about 250 answers a
second, and the answers change far less often than that. An answer from memory costs the
probe's one statement on a connection of its own (no session, no thread of the request pool)
and no endpoint code.

- When the token changes the whole cache is dropped (what it holds is of an older state).
- Concurrent misses of one key at one state wait for the first of them to build the answer
  (no stampede after every commit); if it does not end in a 200 that can be kept, each builds
  its own.
- Only complete 200 answers of at most ``max_bytes / 16`` are kept, at most ``max_bytes`` in
  all (``READ_CACHE_BYTES``; 0 turns the cache off), least recently used dropped first.
- When the probe has no token (the database is down), requests go to the endpoints, which
  answer as they would without the cache (503 ``database_unavailable``).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Hashable
from dataclasses import dataclass
from typing import Any

import anyio
import anyio.to_thread
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app import metrics
from app.db import ChangeProbe

# Operation ids (app.main._operation_id: the endpoint's function name) whose 200 answers are a
# function of the database's state, the path, the query and the caller's key.
CACHED_OPERATIONS = frozenset(
    {
        "list_datasets",
        "get_dataset",
        "list_reductions",
        "get_reduction",
        "list_evaluations",
        "get_evaluation",
        "list_databases",
        "list_versions",
        "get_version",
    }
)
# Paths where those operations live; a GET elsewhere (the web page, /healthz, /metrics) is not
# looked up at all, so it does not pay for a probe.
_CACHED_PREFIXES = ("/datasets", "/reductions", "/evaluations", "/databases")
# One answer may take at most this share of the cache.
_ENTRY_SHARE = 16


@dataclass(frozen=True)
class CachedAnswer:
    headers: tuple[tuple[bytes, bytes], ...]
    body: bytes
    route: Any  # the route that built it, for the request's metrics label


class ResponseCache:
    """Answers of one database state (the event loop's; not thread-safe): a dict bounded in
    bytes, dropped whole when the state changes."""

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self.max_entry_bytes = max(1, max_bytes // _ENTRY_SHARE)
        self._token: Hashable | None = None
        self._answers: OrderedDict[Hashable, CachedAnswer] = OrderedDict()
        self._bytes = 0

    def observe(self, token: Hashable) -> None:
        """A probe saw ``token``: answers of any other state are dropped."""
        if token != self._token:
            self._token = token
            self._answers.clear()
            self._bytes = 0

    def get(self, token: Hashable, key: Hashable) -> CachedAnswer | None:
        if token != self._token:
            return None
        answer = self._answers.get(key)
        if answer is not None:
            self._answers.move_to_end(key)
        return answer

    def put(self, token: Hashable, key: Hashable, answer: CachedAnswer) -> None:
        """Keep ``answer`` if it is of the current state and small enough."""
        size = len(answer.body)
        if token != self._token or size > self.max_entry_bytes:
            return
        previous = self._answers.pop(key, None)
        if previous is not None:
            self._bytes -= len(previous.body)
        self._answers[key] = answer
        self._bytes += size
        while self._bytes > self.max_bytes:
            _key, dropped = self._answers.popitem(last=False)
            self._bytes -= len(dropped.body)

    def __len__(self) -> int:
        return len(self._answers)


class _Pending:
    """The first miss of a key at a state, which the others wait for."""

    def __init__(self) -> None:
        self.done = anyio.Event()
        self.answer: CachedAnswer | None = None


def _request_key(scope: Scope) -> Hashable:
    authorization = b""
    for name, value in scope.get("headers", ()):
        if name == b"authorization":
            authorization = value
            break
    # A digest, not the key itself: the cache's keys do not hold the callers' secrets.
    return (
        scope["path"],
        scope.get("query_string", b""),
        hashlib.sha256(authorization).digest(),
    )


class ReadCacheMiddleware:
    """Serves :data:`CACHED_OPERATIONS` from a :class:`ResponseCache` (see the module)."""

    def __init__(self, app: ASGIApp, cache: ResponseCache, probe: ChangeProbe) -> None:
        self.app = app
        self.cache = cache
        self.probe = probe
        self._pending: dict[Hashable, _Pending] = {}
        # The probe's calls are serialized on its one connection: queue them here, on the event
        # loop, not in threads of the request pool.
        self._probe_limiter = anyio.CapacityLimiter(1)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if (
            scope["type"] != "http"
            or scope["method"] != "GET"
            or not scope["path"].startswith(_CACHED_PREFIXES)
        ):
            await self.app(scope, receive, send)
            return
        # The state is read before anything the answer is built from (app.db.ChangeProbe).
        token = await anyio.to_thread.run_sync(self.probe.token, limiter=self._probe_limiter)
        if token is None:
            await self.app(scope, receive, send)
            return
        self.cache.observe(token)
        key = _request_key(scope)
        answer = self.cache.get(token, key)
        if answer is None and (pending := self._pending.get((token, key))) is not None:
            await pending.done.wait()
            answer = pending.answer
            if answer is not None:
                metrics.read_cache_answered("shared")
        elif answer is not None:
            metrics.read_cache_answered("hit")
        if answer is not None:
            scope["route"] = answer.route
            # Fresh header lists: outer middleware appends to them (X-Request-ID).
            await send(
                {"type": "http.response.start", "status": 200, "headers": list(answer.headers)}
            )
            await send({"type": "http.response.body", "body": answer.body})
            return
        await self._build(scope, receive, send, token, key)

    async def _build(
        self, scope: Scope, receive: Receive, send: Send, token: Hashable, key: Hashable
    ) -> None:
        """Let the endpoint answer; keep the answer if it can be kept."""
        # The first miss of (state, key) leads: later ones wait for it (__call__). One that
        # waited for a leader whose answer could not be kept builds its own.
        led: _Pending | None = None
        if (token, key) not in self._pending:
            led = self._pending[(token, key)] = _Pending()
        status = 0
        headers: tuple[tuple[bytes, bytes], ...] = ()
        chunks: list[bytes] = []
        size = 0
        complete = False

        async def capture(message: Message) -> None:
            nonlocal status, headers, size, complete
            if message["type"] == "http.response.start":
                status = int(message["status"])
                headers = tuple(message.get("headers", ()))
            elif message["type"] == "http.response.body" and status == 200:
                body = message.get("body", b"")
                size += len(body)
                if size <= self.cache.max_entry_bytes:
                    chunks.append(body)
                complete = not message.get("more_body", False)
            await send(message)

        answer: CachedAnswer | None = None
        try:
            await self.app(scope, receive, capture)
            route = scope.get("route")
            if (
                status == 200
                and complete
                and size <= self.cache.max_entry_bytes
                and getattr(route, "name", None) in CACHED_OPERATIONS
            ):
                answer = CachedAnswer(headers=headers, body=b"".join(chunks), route=route)
                self.cache.put(token, key, answer)
            metrics.read_cache_answered("miss")
        finally:
            if led is not None:
                del self._pending[(token, key)]
                led.answer = answer
                led.done.set()
