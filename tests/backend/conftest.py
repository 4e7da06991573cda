"""Fixtures for the backend tests: a migrated SQLite store in a tmp dir per test, an in-process
client, factories for runs, and a real `anycost serve` subprocess on a free loopback port."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient

from backend.main import create_app
from backend.settings import Settings

REPO = Path(__file__).resolve().parents[2]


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
    with TestClient(create_app(settings)) as c:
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


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class LiveServer:
    url: str
    data_dir: Path
    database_url: str
    process: subprocess.Popen
    first_line: str
    log: Path


def start_server(
    data_dir: Path, env: dict[str, str] | None = None, timeout: float = 30
) -> LiveServer:
    """`anycost serve` in a subprocess; returns once /api/health answers."""
    port = free_port()
    cmd = [
        sys.executable,
        "-m",
        "backend.cli",
        "serve",
        "--port",
        str(port),
        "--data-dir",
        str(data_dir),
    ]
    # A file, not a pipe: uvicorn's access log goes to stdout and would fill a pipe nobody reads.
    log = data_dir.parent / f"server-{port}.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "w") as out:
        proc = subprocess.Popen(
            cmd, cwd=REPO, env={**os.environ, **(env or {})}, stdout=out, stderr=subprocess.STDOUT
        )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"anycost serve exited with {proc.returncode}: {log.read_text()}")
        try:
            if httpx.get(f"{url}/api/health", timeout=1).status_code == 200:
                first = log.read_text().splitlines()[0]
                return LiveServer(
                    url, data_dir, f"sqlite:///{data_dir / 'anycost.db'}", proc, first, log
                )
        except httpx.TransportError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError(f"anycost serve did not answer /api/health in time: {log.read_text()}")


def stop_server(server: LiveServer) -> None:
    server.process.terminate()
    try:
        server.process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        server.process.kill()
        server.process.wait()


@pytest.fixture
def live_server(tmp_path: Path) -> Iterator[LiveServer]:
    """A fresh server over its own tmp data dir."""
    server = start_server(tmp_path / "data")
    yield server
    stop_server(server)


@pytest.fixture(scope="module")
def module_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """One server for a whole test module (a start costs a second or two); tests make their own runs."""
    server = start_server(tmp_path_factory.mktemp("server") / "data")
    yield server
    stop_server(server)
