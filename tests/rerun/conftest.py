"""Fixtures for the Rerun tests: a real `anycost serve` on a tmp data dir, one tiny training run
with ``record_rollouts`` that reports to it over HTTP, and headless Chromium via Playwright."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from rerun_helpers import RecordedRun, train_recorded
from support.server import ServerProcess


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    server = ServerProcess.start(tmp_path_factory.mktemp("rerun") / "data", timeout=30)
    yield server
    server.stop()


@pytest.fixture(scope="session")
def recorded(server: ServerProcess, tmp_path_factory: pytest.TempPathFactory) -> RecordedRun:
    return train_recorded(server.url, tmp_path_factory.mktemp("spill"))
