"""API keys: creation, listing, revocation and the lookup every request makes.

A key is ``slk_`` followed by 32 random bytes in URL-safe base64 (``secrets.token_urlsafe``):
the prefix makes a leaked key recognizable (secret scanners, logs), the 256 random bits make it
unguessable. Only its SHA-256 is stored. A password needs a slow, salted hash because people
choose few of them; a 256-bit random token cannot be brute-forced from its hash, so a fast
hash loses nothing and keeps the per-request lookup cheap (an indexed equality on the hash).

Every request looks its key up in the database (no cache), so a revocation committed by any
process (``slimloc keys revoke``, another API process) refuses the key on the next request
everywhere.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from dataclasses import dataclass
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.core.errors import InputError
from app.models import KEY_SCOPES, ApiKey, utcnow
from app.services.errors import NotFoundError

KEY_PREFIX = "slk_"
BOOTSTRAP_KEY_NAME = "bootstrap-admin"
# What each scope may do, in increasing order: a scope allows everything below it.
_SCOPE_RANK = {scope: rank for rank, scope in enumerate(KEY_SCOPES)}


@dataclass(frozen=True)
class Caller:
    """Who makes a request: an API key's id and scope. ``key_id`` is None only with
    ``AUTH=off``, where every caller is an admin."""

    key_id: str | None
    scope: str

    @property
    def is_admin(self) -> bool:
        return self.scope == "admin"

    def allows(self, scope: str) -> bool:
        """True when this caller's scope includes ``scope`` (admin > write > read)."""
        return _SCOPE_RANK[self.scope] >= _SCOPE_RANK[scope]


ANONYMOUS_ADMIN = Caller(key_id=None, scope="admin")


def hash_key(token: str) -> str:
    """Hex SHA-256 of a token (see the module docstring for why a fast hash is right)."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def new_token() -> str:
    return KEY_PREFIX + secrets.token_urlsafe(32)


def key_json(row: ApiKey, token: str | None = None) -> dict[str, Any]:
    """The public description of a key; ``token`` only right after creation."""
    out: dict[str, Any] = {
        "id": row.id,
        "name": row.name,
        "scope": row.scope,
        "created_at": row.created_at.isoformat(),
    }
    if token is not None:
        out["key"] = token
    else:
        out["revoked_at"] = row.revoked_at.isoformat() if row.revoked_at else None
    return out


def create_key(*, session: Session, scope: str, name: str) -> tuple[ApiKey, str]:
    """Add a key (committed); returns the row and the token, which is not stored anywhere."""
    if scope not in KEY_SCOPES:
        raise InputError(
            f"unknown scope {scope!r}; accepted: {', '.join(KEY_SCOPES)}", field="scope"
        )
    name = name.strip()
    if not name or len(name) > 255:
        raise InputError("a key needs a name of 1-255 characters", field="name")
    token = new_token()
    row = ApiKey(name=name, scope=scope, key_hash=hash_key(token), created_at=utcnow())
    session.add(row)
    session.commit()
    return row, token


def list_keys(*, session: Session) -> list[ApiKey]:
    return list(session.scalars(select(ApiKey).order_by(ApiKey.created_at, ApiKey.id)))


def revoke_key(*, session: Session, key_id: str) -> ApiKey:
    """Revoke a key (committed); revoking a revoked key changes nothing."""
    row = session.get(ApiKey, key_id)
    if row is None:
        raise NotFoundError(f"no API key with id {key_id!r}", field="id")
    if row.revoked_at is None:
        row.revoked_at = utcnow()
        session.commit()
    return row


def authenticate(*, session: Session, token: str) -> Caller | None:
    """The caller a token stands for, or None for an unknown or revoked key."""
    if not token.startswith(KEY_PREFIX):
        return None
    digest = hash_key(token)
    row = session.scalar(select(ApiKey).where(ApiKey.key_hash == digest))
    # The lookup found the row by the hash; comparing again in constant time costs nothing and
    # keeps the decision itself free of a timing signal.
    if row is None or not hmac.compare_digest(row.key_hash, digest) or row.revoked_at is not None:
        return None
    return Caller(key_id=row.id, scope=row.scope)


def create_bootstrap_key(*, session: Session) -> str | None:
    """On a database that has never had a key: create an admin key and return its token (to be
    printed once). None when any key, even a revoked one, exists."""
    if session.scalar(select(func.count()).select_from(ApiKey)):
        return None
    _row, token = create_key(session=session, scope="admin", name=BOOTSTRAP_KEY_NAME)
    return token
