"""Fixtures for the backend tests: a migrated SQLite store in a tmp dir per test, an in-process
client, factories for runs, and one real `anycost serve` per module (`live_server`, one per test, is
in tests/conftest.py: the tracker's tests in tests/storage use it too)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from support.server import ServerProcess, local_client

from backend.main import create_app
from backend.settings import Settings


@pytest.fixture
def settings(db_url: str, tmp_path: Path) -> Settings:
    """Server settings over a migrated, empty database (SQLite, and PostgreSQL when configured:
    `db_url` comes from tests/conftest.py)."""
    # frontend_dist points at a folder that does not exist unless a test builds one.
    return Settings(
        database_url=db_url,
        data_dir=tmp_path / "data",
        frontend_dist=tmp_path / "dist",
        api_token=None,
    )


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    with local_client(create_app(settings)) as c:
        yield c


@pytest.fixture
def make_run(client: TestClient) -> Callable[..., dict[str, Any]]:
    """Factory: POST /api/runs with sensible defaults, returning the created run."""

    def make(**fields: Any) -> dict[str, Any]:
        body = {"task": "cartpole-swingup", "method": "constrained", "seed": 0, **fields}
        r = client.post("/api/runs", json=body)
        assert r.status_code == 201, r.text
        return r.json()

    return make


@pytest.fixture(scope="module")
def module_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    """One server for a whole test module (a start costs a second or two); tests make their own runs."""
    server = ServerProcess.start(tmp_path_factory.mktemp("server") / "data", timeout=30)
    yield server
    server.stop()
