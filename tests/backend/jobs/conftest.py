"""Fixtures for the jobs tests: started apps whose scheduler runs real trainer processes."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from support.databases import copy_sqlite
from support.jobs import job_settings
from support.server import local_client

from backend.main import create_app


@pytest.fixture
def make_client(tmp_path: Path, migrated_sqlite: Path) -> Iterator[Callable[..., TestClient]]:
    """Factory: `make_client(max_jobs=1)` → a started TestClient (closed at the end). Clients of
    one test share the SQLite database under tmp_path/data (a copy of the session's migrated one)
    unless they are given a database_url."""
    opened: list[TestClient] = []

    def make(**overrides: Any) -> TestClient:
        db = tmp_path / "data" / "anycost.db"
        if "database_url" not in overrides and not db.exists():
            copy_sqlite(migrated_sqlite, db)
        c = local_client(create_app(job_settings(tmp_path, **overrides)))
        c.__enter__()
        opened.append(c)
        return c

    yield make
    for c in reversed(opened):
        c.__exit__(None, None, None)


@pytest.fixture
def client(make_client: Callable[..., TestClient]) -> TestClient:
    return make_client()
