"""What the dashboard's browser tests share besides fixtures: the server, the built dashboard,
Chromium's path and flags. A module of its own (not conftest) so that tests can import it by a
name no other test folder uses."""

from __future__ import annotations

import contextlib
import shutil
import subprocess
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
from dashboard_seed import SeededRun
from support.paths import REPO
from support.server import ServerProcess

DIST = REPO / "frontend" / "dist"
ARTIFACTS = REPO / "test-artifacts"
from chromium import CHROMIUM, CHROMIUM_ARGS  # noqa: E402, F401


@dataclass
class Dashboard:
    url: str
    api: httpx.Client
    runs: list[SeededRun]


def _ensure_built() -> None:
    """The tests drive the built dashboard; build it when it is missing and npm is at hand."""
    if (DIST / "index.html").is_file():
        return
    npm = shutil.which("npm")
    if npm is None:
        pytest.skip("frontend/dist is not built and npm is missing (make frontend)")
    front = REPO / "frontend"
    if not (front / "node_modules").is_dir():
        subprocess.run([npm, "ci", "--no-audit", "--no-fund"], cwd=front, check=True)
    subprocess.run([npm, "run", "build"], cwd=front, check=True)


@contextlib.contextmanager
def serve(data: Path) -> Iterator[str]:
    """A real `anycost serve` (local job executor) over `data` on a free port; yields its URL."""
    _ensure_built()
    server = ServerProcess.start(data, timeout=30)
    try:
        yield server.url
    finally:
        server.stop()
