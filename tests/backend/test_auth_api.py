"""With ANYCOST_API_TOKEN set, every write needs the bearer token; reads stay open."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from backend.main import create_app
from backend.settings import Settings

TOKEN = "s3cret-token"


@pytest.fixture
def guarded(settings: Settings, monkeypatch: pytest.MonkeyPatch) -> Iterator[TestClient]:
    # Through the environment, as a user would configure it.
    monkeypatch.setenv("ANYCOST_API_TOKEN", TOKEN)
    s = Settings(database_url=settings.database_url, data_dir=settings.data_dir)
    assert s.api_token == TOKEN
    with TestClient(create_app(s)) as c:
        yield c


def test_writes_need_the_token(guarded: TestClient) -> None:
    good = {"Authorization": f"Bearer {TOKEN}"}
    for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": f"Basic {TOKEN}"}):
        r = guarded.post("/api/runs", json={}, headers=headers)
        assert r.status_code == 401, headers
        assert "token" in r.json()["detail"]
        assert r.headers["www-authenticate"] == "Bearer"
    r = guarded.post("/api/runs", json={"name": "ok"}, headers=good)
    assert r.status_code == 201
    rid = r.json()["id"]
    metrics = {"k": {"step": [1], "value": [1.0]}}
    assert guarded.post(f"/api/runs/{rid}/metrics", json=metrics).status_code == 401
    assert guarded.patch(f"/api/runs/{rid}", json={"notes": "x"}).status_code == 401
    assert guarded.delete(f"/api/runs/{rid}").status_code == 401
    assert guarded.post(f"/api/runs/{rid}/metrics", json=metrics, headers=good).status_code == 200


def test_reads_are_open(guarded: TestClient) -> None:
    good = {"Authorization": f"Bearer {TOKEN}"}
    rid = guarded.post("/api/runs", json={}, headers=good).json()["id"]
    for path in ("/api/health", "/api/runs", f"/api/runs/{rid}", f"/api/runs/{rid}/metrics",
                 "/api/runs.csv", "/api/experiments", "/docs"):  # fmt: skip
        assert guarded.get(path).status_code == 200, path


def test_no_token_configured_means_open_writes(client: TestClient) -> None:
    assert client.post("/api/runs", json={}).status_code == 201
