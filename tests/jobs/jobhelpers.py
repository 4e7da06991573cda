"""Helpers of the jobs tests: tiny training configs, settings for an app whose scheduler runs
real trainer processes on a migrated SQLite store in a tmp dir, and waiting helpers."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
from fastapi.testclient import TestClient

from backend.settings import Settings
from storage import migrate

REPO = Path(__file__).resolve().parents[2]
RAY_NETNS_ENV = "ANYCOST_RAY_TEST_INSIDE_NETNS"
"""set (by test_jobs_ray.py) inside the loopback-only namespace that ray_inside_netns.py runs in"""

# A few hundred env steps with everything that costs time (evaluation, the first updates) cut
# down, so one job takes seconds of CPU; evaluation and checkpoints still happen.
TINY: dict[str, Any] = {
    "task": "cartpole-swingup",
    "method": "constrained",
    "steps": 300,
    "eval_every": 300,
    "eval_episodes": 1,
    "eval_max_steps": 50,
    "log_every": 100,
    "checkpoint_every": 100,
    "learning_starts": 100,
    "batch_size": 8,
    "num_samples": 4,
}


def tiny(**overrides: Any) -> dict[str, Any]:
    return {**TINY, **overrides}


def long_job(**overrides: Any) -> dict[str, Any]:
    """A job that runs until cancelled (checkpoints often, so a resume has one to start from)."""
    return tiny(
        steps=1_000_000, eval_every=1_000_000, checkpoint_every=50, log_every=50, **overrides
    )


def wait_for(predicate: Callable[[], Any], timeout: float, what: str, every: float = 0.3) -> Any:
    """Poll until `predicate()` is truthy; fail naming `what` after `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")


def job_settings(tmp_path: Path, **overrides: Any) -> Settings:
    """Settings for an app that runs jobs quickly: short poll, heartbeat and grace periods."""
    values: dict[str, Any] = {
        "data_dir": tmp_path / "data",
        "frontend_dist": tmp_path / "dist",
        "api_token": None,
        "max_jobs": 2,
        "scheduler_poll_interval": 0.2,
        "heartbeat_interval": 1.0,
        "cancel_grace": 20.0,
        **overrides,
    }
    s = Settings(**values)
    migrate.upgrade(s.database_url)
    return s


def job_of(client: TestClient | httpx.Client, job_id: int) -> dict[str, Any]:
    r = client.get(f"/api/jobs/{job_id}")
    assert r.status_code == 200, r.text
    return r.json()


def wait_state(
    client: TestClient | httpx.Client, job_id: int, states: tuple[str, ...], timeout: float
) -> dict:
    return wait_for(
        lambda: (j := job_of(client, job_id))["state"] in states and j,
        timeout,
        f"job {job_id} to be {' or '.join(states)}",
    )


def wait_step(client: TestClient | httpx.Client, job_id: int, step: int, timeout: float) -> dict:
    """Until the job's run has logged metrics at or past env step `step`."""
    return wait_for(
        lambda: (j := job_of(client, job_id))["progress"]["steps_done"] >= step and j,
        timeout,
        f"job {job_id} to reach step {step}",
    )


@dataclass
class Server:
    """An `anycost serve` subprocess on a free loopback port; `client` speaks to it (the same
    interface as a TestClient, so the helpers above work on both)."""

    url: str
    process: subprocess.Popen
    log: Path

    def __post_init__(self) -> None:
        self.client = httpx.Client(base_url=self.url, timeout=30)

    def stop(self) -> None:
        self.client.close()
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=40)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def start_server(data_dir: Path, env: dict[str, str], timeout: float = 60) -> Server:
    """Start `anycost serve` with `env` added; returns once /api/health answers."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    data_dir.mkdir(parents=True, exist_ok=True)
    log = data_dir.parent / f"serve-{port}.log"
    cmd = [sys.executable, "-m", "backend.cli", "serve", "--port", str(port), "--data-dir", str(data_dir)]  # fmt: skip
    with open(log, "w") as out:
        proc = subprocess.Popen(
            cmd, cwd=REPO, env={**os.environ, **env}, stdout=out, stderr=subprocess.STDOUT
        )
    server = Server(f"http://127.0.0.1:{port}", proc, log)

    def healthy() -> bool:
        if proc.poll() is not None:
            raise AssertionError(f"anycost serve exited: {log.read_text()}")
        try:
            return httpx.get(server.url + "/api/health", timeout=1).status_code == 200
        except httpx.TransportError:
            return False

    wait_for(healthy, timeout, "anycost serve to answer /api/health", every=0.2)
    return server
