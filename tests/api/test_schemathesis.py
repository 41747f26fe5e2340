"""Schemathesis over the committed spec (openapi.json): every operation, with its examples,
boundary values (coverage phase: the minimum and maximum of every bound and one past them,
huge integers, empty lists, ...) and generated inputs, valid and invalid, under a fixed seed.

Checked: no 5xx, every response matches the status codes, content types, headers and body
schemas the spec documents, and inputs the spec forbids are refused. On the code before issue 12
this found the OverflowError of offsets and versions beyond int64 (500) and the undocumented 400
of unparseable bodies. The app runs with its lifespan on an SQLite file and no worker processes
(queued jobs stay queued).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    negative_data_rejection,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from app.db import migrate
from app.main import create_app
from app.openapi import OPENAPI_PATH
from app.services.keys import create_key
from tests.api.conftest import make_settings

pytestmark = pytest.mark.slow

SCHEMA = schemathesis.openapi.from_path(OPENAPI_PATH)
# Generated examples per operation, besides the explicit and boundary ones: with the fixed seed
# (derandomize) the whole run takes under a minute on 2 cores.
EXAMPLES = 40
CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
    negative_data_rejection,
]


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    data_dir: Path = tmp_path_factory.mktemp("schemathesis")
    return create_app(make_settings(data_dir, f"sqlite:///{data_dir / 'slimloc.db'}", workers=0))


@pytest.fixture(scope="module")
def admin_headers(app) -> dict[str, str]:  # type: ignore[no-untyped-def]
    """An admin key, so that the operations run past the key check (AUTH=required)."""
    migrate(app.state.settings.database_url)
    with app.state.session_factory() as session:
        _row, token = create_key(session=session, scope="admin", name="schemathesis")
    return {"Authorization": f"Bearer {token}"}


@SCHEMA.parametrize()
@settings(
    max_examples=EXAMPLES,
    derandomize=True,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    database=None,
)
def test_api_conforms_to_its_spec(app, admin_headers, case: schemathesis.Case) -> None:  # type: ignore[no-untyped-def]
    case.call_and_validate(app=app, checks=CHECKS, headers=admin_headers)
