"""Helpers of the jobs tests: tiny training configs, settings for an app whose scheduler runs
real trainer processes on a migrated SQLite store in a tmp dir, and waiting helpers (which take
a TestClient or a `support.server.ServerProcess`'s client alike)."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
from fastapi.testclient import TestClient

from backend.settings import Settings
from storage import migrate
from support.patience import patient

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
    """A job that runs until cancelled (checkpoints often, so a resume has one to start from).
    Not compiled: its 10**6 steps would switch torch.compile on (compile="auto"), whose 10-40 s
    (minutes on a loaded 2-core machine) every attempt would pay before its first step."""
    return tiny(
        **{"steps": 1_000_000, "eval_every": 1_000_000, "checkpoint_every": 50, "log_every": 50,
           "compile": "off", **overrides}
    )  # fmt: skip


def wait_for(predicate: Callable[[], Any], timeout: float, what: str, every: float = 0.3) -> Any:
    """Poll until `predicate()` is truthy; fail naming `what` after `patient(timeout)` seconds."""
    timeout = patient(timeout)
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
