"""Fixtures for the jobs tests: started apps whose scheduler runs real trainer processes."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from support.jobs import job_settings
from support.server import local_client

from backend.main import create_app


@pytest.fixture
def make_client(tmp_path: Path) -> Iterator[Callable[..., TestClient]]:
    """Factory: `make_client(max_jobs=1)` → a started TestClient (closed at the end)."""
    opened: list[TestClient] = []

    def make(**overrides: Any) -> TestClient:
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
