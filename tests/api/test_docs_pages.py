"""/docs and /redoc work without the internet: their scripts, styles and icon are this
package's files (app/web/static/vendor), not a CDN's."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.web import STATIC_DIR
from tests.api.conftest import make_settings

_ASSET = re.compile(r"""(?:src|href)=["']([^"']+)["']""")
_EXTERNAL = re.compile(r"""https?://""")


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    data_dir = tmp_path_factory.mktemp("docs")
    settings = make_settings(data_dir, f"sqlite:///{data_dir / 'slimloc.db'}", workers=0)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


@pytest.mark.parametrize(
    ("page", "script"), [("/docs", "swagger-ui-bundle.js"), ("/redoc", "redoc.standalone.js")]
)
def test_docs_page_loads_only_local_assets(client: TestClient, page: str, script: str) -> None:
    response = client.get(page)
    assert response.status_code == 200
    html = response.text
    assert not _EXTERNAL.search(html), _EXTERNAL.findall(html)  # no CDN, no fonts, no validator
    assets = _ASSET.findall(html)
    assert f"/web/vendor/{script}" in assets
    for url in assets:
        asset = client.get(url)
        assert asset.status_code == 200, url
        assert len(asset.content) > 100, url
    assert "'/openapi.json'" in html or '"/openapi.json"' in html


def test_swagger_ui_asks_no_validator(client: TestClient) -> None:
    # Swagger UI's default sends the spec's URL to validator.swagger.io for a badge.
    assert '"validatorUrl": null' in client.get("/docs").text


def test_vendored_files_are_packaged_and_recorded() -> None:
    import tomllib

    vendor = STATIC_DIR / "vendor"
    pyproject = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())
    patterns = pyproject["tool"]["setuptools"]["package-data"]["app.web"]
    packaged = {p.name for pattern in patterns for p in STATIC_DIR.parent.glob(pattern)}
    readme = (vendor / "README.md").read_text()
    for name in (
        "swagger-ui-bundle.js",
        "swagger-ui.css",
        "favicon-32x32.png",
        "redoc.standalone.js",
    ):
        assert name in packaged, name
        assert name in readme, name  # its version, licence and checksum are recorded
