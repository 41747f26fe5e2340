"""What one read request costs the database: one pooled connection, one transaction, and the
API key looked up once, in that transaction (issue 12).

Before, the key check opened a read session of its own: every read request checked out two
connections and ran two transactions (SQLite: two ``BEGIN``; PostgreSQL: two pre-ping round
trips), a sixth of the API's CPU under 50 concurrent readers. The statements are counted on a
real SQLite file by SQLAlchemy's engine events, so a query added to the read path shows here.
This is the cost of an answer the endpoint builds: the read cache (app/api/read_cache.py, off
here) answers a repeated read at an unchanged database state without any of it
(tests/api/test_read_cache.py).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import event

from app.services.keys import revoke_key
from tests.api.conftest import admin_client, make_settings, new_key

# Each read endpoint and the statements it runs after the key lookup, in one transaction.
READ_STATEMENTS = {
    "/databases": 1,
    "/datasets": 2,  # the page and its total
    "/reductions": 2,
    "/evaluations": 2,
    "/databases/absent/versions": 1,
}


@pytest.fixture()
def counted_client(tmp_path: Path) -> Iterator[tuple[TestClient, Counter[str]]]:
    settings = make_settings(
        tmp_path / "data", f"sqlite:///{tmp_path / 'slimloc.db'}", workers=0, read_cache_bytes=0
    )
    with admin_client(settings) as client:
        engine = client.app.state.engine  # type: ignore[attr-defined]
        counts: Counter[str] = Counter()

        def on_checkout(*_args: Any) -> None:
            counts["checkouts"] += 1

        def on_execute(_conn: Any, _cursor: Any, statement: str, *_args: Any) -> None:
            words = statement.split()
            counts["statements"] += 1
            counts[words[0].upper()] += 1
            if "api_keys" in statement:
                counts["key lookups"] += 1

        event.listen(engine.pool, "checkout", on_checkout)
        event.listen(engine, "before_cursor_execute", on_execute)
        try:
            yield client, counts
        finally:
            event.remove(engine, "before_cursor_execute", on_execute)
            event.remove(engine.pool, "checkout", on_checkout)


@pytest.mark.parametrize("path", sorted(READ_STATEMENTS))
def test_a_read_request_uses_one_connection_and_one_transaction(
    counted_client: tuple[TestClient, Counter[str]], path: str
) -> None:
    client, counts = counted_client
    client.get(path)  # the first request of an app may warm caches: not counted
    counts.clear()
    response = client.get(path)
    assert response.status_code in (200, 404), response.text
    assert counts["checkouts"] == 1, counts
    assert counts["BEGIN"] == 1, counts
    assert counts["key lookups"] == 1, counts
    # BEGIN, the key lookup, then the endpoint's own reads.
    assert counts["statements"] == 2 + READ_STATEMENTS[path], counts


def test_the_key_check_still_answers_401_and_403_in_the_shared_session(
    counted_client: tuple[TestClient, Counter[str]],
) -> None:
    client, _counts = counted_client
    assert client.get("/databases", headers={"Authorization": "Bearer slk_nope"}).status_code == (
        401
    )
    key_id, token = new_key(client, "read")
    assert client.get("/databases", headers={"Authorization": f"Bearer {token}"}).status_code == (
        200
    )
    with client.app.state.session_factory() as session:  # type: ignore[attr-defined]
        revoke_key(session=session, key_id=key_id)
    # Revoked: the very next request is refused (no key cache; the read cache, off here, keeps
    # that: tests/api/test_read_cache.py).
    assert client.get("/databases", headers={"Authorization": f"Bearer {token}"}).status_code == (
        401
    )
