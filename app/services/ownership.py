"""Ownership: a dataset, a job and a database name belong to the key that created them.

Changing one (publishing into a database, cancelling a job, deleting) is for its owner or an
admin; reading and localizing are for any read key. Rows created with ``AUTH=off`` (or before
keys existed) have no owner: only admins change them.
"""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.models import ApiKey, Database
from app.services.errors import ForbiddenError
from app.services.keys import Caller


def require_owner(
    caller: Caller, owner_key_id: str | None, *, what: str, action: str, field: str | None
) -> None:
    """403 unless ``caller`` owns the thing (``owner_key_id``) or is an admin."""
    if caller.is_admin or (owner_key_id is not None and caller.key_id == owner_key_id):
        return
    raise ForbiddenError(
        f"{what} belongs to another key; only its owner or an admin may {action}", field=field
    )


def require_publisher(
    *, session: Session, name: str, caller: Caller, field: str | None = "database"
) -> None:
    """403 unless ``caller`` may publish into database ``name`` (new, its own, or an admin)."""
    database = session.get(Database, name)
    if database is not None:
        require_owner(
            caller,
            database.owner_key_id,
            what=f"database {name!r}",
            action="publish new versions into it",
            field=field,
        )


def job_owner(session: Session, owner_key_id: str | None) -> Caller:
    """The caller a job acts for when its worker publishes (the key's scope now: an admin whose
    key was revoked meanwhile no longer publishes into others' databases)."""
    if owner_key_id is None:
        return Caller(key_id=None, scope="admin")
    key = session.get(ApiKey, owner_key_id)
    scope = key.scope if key is not None and key.revoked_at is None else "read"
    return Caller(key_id=owner_key_id, scope=scope)
