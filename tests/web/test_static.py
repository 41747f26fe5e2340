"""The page's files are served from the package, and every request the page makes is an
operation of the public API (nothing the page can do that the API cannot)."""

from __future__ import annotations

import json
import re
from pathlib import Path

from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app
from app.web import STATIC_DIR
from tests.backends import REPO_ROOT

# A path literal of app.js: "/datasets" or `/databases/${name}/versions/${v}/archive`.
PATH_LITERAL = re.compile(r"""[`"](/[a-z][^`"?\s]*)""")


def test_page_and_its_files_are_served(tmp_path: Path) -> None:
    with TestClient(create_app(Settings(data_dir=tmp_path, workers=0))) as client:
        page = client.get("/")
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        assets = re.findall(r'(?:src|href)="(/web/[^"]+)"', page.text)
        assert sorted(assets) == ["/web/app.js", "/web/style.css"]
        for asset in assets + ["/web/api.js"]:
            response = client.get(asset)
            assert response.status_code == 200, asset
            assert response.content == (STATIC_DIR / asset.removeprefix("/web/")).read_bytes()
        assert "javascript" in client.get("/web/app.js").headers["content-type"]
        # The page is not an API operation: it stays out of the spec.
        assert "/" not in client.get("/openapi.json").json()["paths"]
        assert client.get("/web/../app/main.py").status_code == 404


def test_every_request_of_the_page_is_a_public_operation() -> None:
    spec = json.loads((REPO_ROOT / "openapi.json").read_text())
    operations = [
        re.compile("^" + re.sub(r"\{[^}]+\}", "[^/]+", path) + "$") for path in spec["paths"]
    ]
    script = (STATIC_DIR / "app.js").read_text()
    used = {re.sub(r"\$\{[^}]+\}", "x", literal) for literal in PATH_LITERAL.findall(script)}
    assert {"/datasets", "/reductions", "/localize", "/evaluations"} <= used
    assert any(path.endswith("/top-view") for path in used)
    unknown = sorted(path for path in used if not any(op.match(path) for op in operations))
    assert unknown == []
    # Requests go through api.js only (which adds the API key): no stray fetch elsewhere.
    assert "fetch(" not in script and "XMLHttpRequest" not in script
