"""``slimloc keys create|list|revoke`` and ``slimloc sweep``: administration on the configured
``DATABASE_URL`` (and ``STORAGE_DIR``), without a running server."""

from __future__ import annotations

import argparse
from typing import Any

from app.cli.output import emit_json


def register(subparsers: Any) -> None:
    keys = subparsers.add_parser(
        "keys",
        help="create, list and revoke API keys (on DATABASE_URL; no server needed)",
        description="Manage the API keys that requests send as 'Authorization: Bearer <key>'. "
        "Scopes: read (every GET and POST /localize), write (read + uploads, reductions, "
        "evaluations, cancelling and deleting its own), admin (everything, anyone's data).",
    )
    actions = keys.add_subparsers(dest="action", required=True, metavar="ACTION")
    create = actions.add_parser(
        "create",
        help="create a key and print it (the only time it is shown)",
        description='Print {"id", "name", "scope", "key", "created_at"}; only a hash of the '
        "key is stored, so keep the key now.",
    )
    create.add_argument("--scope", required=True, choices=("read", "write", "admin"))
    create.add_argument("--name", required=True, help="who or what the key is for")
    create.set_defaults(handler=create_command)
    listing = actions.add_parser("list", help="list keys as JSON (never the keys themselves)")
    listing.set_defaults(handler=list_command)
    revoke = actions.add_parser(
        "revoke", help="revoke a key by id; every API process refuses it from the next request"
    )
    revoke.add_argument("id", help="the key's id (from `slimloc keys list`)")
    revoke.set_defaults(handler=revoke_command)

    sweep = subparsers.add_parser(
        "sweep",
        help="remove stored files that no row refers to",
        description="Remove dataset folders, version directories, archives and previews whose "
        "rows are gone (a deletion whose process died between the rows and the files) and "
        "abandoned staging folders. `slimloc serve` runs it at start-up.",
    )
    sweep.add_argument(
        "--grace-s",
        type=float,
        help="leave files younger than this many seconds (default: SWEEP_GRACE_S or 3600)",
    )
    sweep.set_defaults(handler=sweep_command)


def _session():  # type: ignore[no-untyped-def]
    from app.config import get_settings
    from app.db import get_engine, migrate, session_factory

    settings = get_settings()
    migrate(settings.database_url)
    return session_factory(get_engine(settings.database_url))()


def create_command(args: argparse.Namespace) -> int:
    from app.services.keys import create_key, key_json

    with _session() as session:
        row, token = create_key(session=session, scope=args.scope, name=args.name)
        emit_json(key_json(row, token), None)
    return 0


def list_command(_args: argparse.Namespace) -> int:
    from app.services.keys import key_json, list_keys

    with _session() as session:
        emit_json([key_json(row) for row in list_keys(session=session)], None)
    return 0


def revoke_command(args: argparse.Namespace) -> int:
    from app.services.keys import key_json, revoke_key

    with _session() as session:
        emit_json(key_json(revoke_key(session=session, key_id=args.id)), None)
    return 0


def sweep_command(args: argparse.Namespace) -> int:
    from app.config import get_settings
    from app.core.errors import InputError
    from app.services.deletion import sweep
    from app.store import ArtifactStore

    if args.grace_s is not None and args.grace_s < 0:
        raise InputError(f"must be >= 0, got {args.grace_s}", field="--grace-s")
    settings = get_settings()
    grace = settings.sweep_grace_s if args.grace_s is None else args.grace_s
    with _session() as session:
        removed = sweep(session=session, store=ArtifactStore(settings.artifacts_dir), grace_s=grace)
    emit_json({"removed": removed}, None)
    return 0
