"""Fixtures for the Rerun tests: a real `anycost serve` on a tmp data dir, one tiny training run
with ``record_rollouts`` that reports to it over HTTP, and headless Chromium via Playwright."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator

import httpx
import pytest
from rerun_helpers import (
    REPO,
    RecordedRun,
    Server,
    free_port,
    train_recorded,
)


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    data = tmp_path_factory.mktemp("rerun") / "data"
    port = free_port()
    log = data.parent / "server.log"
    cmd = [
        sys.executable,
        "-m",
        "backend.cli",
        "serve",
        "--port",
        str(port),
        "--data-dir",
        str(data),
    ]
    with open(log, "w") as out:
        proc = subprocess.Popen(cmd, cwd=REPO, stdout=out, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 30
        while True:
            if proc.poll() is not None:
                raise RuntimeError(f"anycost serve exited: {log.read_text()}")
            try:
                if httpx.get(f"{url}/api/health", timeout=1).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError(f"anycost serve did not start: {log.read_text()}")
            time.sleep(0.1)
        yield Server(url, data)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture(scope="session")
def recorded(server: Server, tmp_path_factory: pytest.TempPathFactory) -> RecordedRun:
    return train_recorded(server.url, tmp_path_factory.mktemp("spill"))
