"""Alembic migrations of the service schema; applied by :func:`app.db.migrate` on start-up."""
