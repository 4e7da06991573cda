"""The app as a whole: health, /docs, the dashboard at "/", error hygiene, no torch import."""

from __future__ import annotations

import subprocess
import sys

from fastapi.testclient import TestClient
from support.paths import REPO
from support.patience import patient
from support.server import local_client

from backend.main import create_app
from backend.settings import Settings


def test_health_names_the_database(client: TestClient, settings: Settings) -> None:
    body = client.get("/api/health").json()
    assert body["status"] == "ok"
    assert body["database"] == settings.database_kind
    assert body["version"]


def test_docs_and_openapi_are_served(client: TestClient) -> None:
    assert client.get("/docs").status_code == 200
    paths = client.get("/openapi.json").json()["paths"]
    for path in ("/api/runs", "/api/runs/{run_id}/metrics", "/api/metrics", "/api/stream"):
        assert path in paths


def test_placeholder_page_when_dashboard_not_built(client: TestClient) -> None:
    r = client.get("/")
    assert r.status_code == 200
    assert "not built" in r.text and 'href="/docs"' in r.text


def test_built_dashboard_with_spa_fallback(settings: Settings) -> None:
    dist = settings.frontend_dist
    (dist / "assets").mkdir(parents=True)
    (dist / "index.html").write_text("<html>anycost dashboard</html>")
    (dist / "assets" / "app.js").write_text("console.log(1)")
    with local_client(create_app(settings)) as c:
        assert "anycost dashboard" in c.get("/").text
        assert c.get("/assets/app.js").text == "console.log(1)"
        # client-side routes load the single page; unknown API paths stay JSON 404s
        assert "anycost dashboard" in c.get("/runs/12/charts").text
        r = c.get("/api/no-such-thing")
        assert r.status_code == 404 and "detail" in r.json()
        # a path that climbs out of dist gets the page, not the file
        assert "anycost dashboard" in c.get("/assets/..%2F..%2Fdata%2Fanycost.db").text


def test_unexpected_error_is_500_without_traceback(settings: Settings) -> None:
    app = create_app(settings)

    def broken() -> None:
        raise RuntimeError("secret internals at /home/someone")

    app.state.store.list_experiments = broken
    with local_client(app, raise_server_exceptions=False) as c:
        r = c.get("/api/experiments")
    assert r.status_code == 500
    assert r.json() == {"detail": "internal server error"}
    assert "secret" not in r.text and "Traceback" not in r.text


def test_backend_never_imports_torch() -> None:
    code = (
        "import sys\n"
        "import backend.main, backend.cli\n"
        "from backend.api import api_router\n"
        "assert 'torch' not in sys.modules, 'backend imported torch'\n"
    )
    subprocess.run([sys.executable, "-c", code], cwd=REPO, check=True, timeout=patient(60))


def test_experiments_create_and_list(client: TestClient) -> None:
    r = client.post(
        "/api/experiments", json={"name": "sweep-alpha", "description": "fixed penalty"}
    )
    assert r.status_code == 201
    assert r.json()["name"] == "sweep-alpha"
    names = [e["name"] for e in client.get("/api/experiments").json()["data"]]
    assert "sweep-alpha" in names
    dup = client.post("/api/experiments", json={"name": "sweep-alpha"})
    assert dup.status_code == 409 and "already exists" in dup.json()["detail"]
    missing = client.post("/api/experiments", json={})
    assert missing.status_code == 422 and missing.json()["detail"][0]["loc"] == ["body", "name"]
