"""Restart recovery: `anycost serve` killed with SIGKILL while two jobs run, then started again.

The trainers must not outlive the backend as orphans (they get SIGTERM from the kernel, write a
checkpoint and exit); the new backend finds the two jobs whose process is gone, requeues them
and resumes each one from its checkpoint in the same run, keeping every metric stored so far.
"""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
from support.jobs import job_of, long_job, wait_for, wait_state, wait_step
from support.server import ServerProcess

from backend.jobs.local import pid_alive

pytestmark = pytest.mark.slow  # `anycost serve` and its trainer processes

ENV = {
    "ANYCOST_MAX_JOBS": "2",
    "ANYCOST_SCHEDULER_POLL_INTERVAL": "0.2",
    "ANYCOST_HEARTBEAT_INTERVAL": "1",
    "ANYCOST_CANCEL_GRACE": "20",
}


def _steps(client, run_id: int) -> list[int]:
    r = client.get(f"/api/runs/{run_id}/metrics", params={"keys": "env/steps_per_s", "max_points": 100_000})  # fmt: skip
    return r.json()["series"]["env/steps_per_s"]["step"]


def _last_checkpoint(client, run_id: int) -> int:
    r = client.get(f"/api/runs/{run_id}/artifacts", params={"kind": "checkpoint"})
    return max(a["step"] for a in r.json()["data"])


def test_sigkill_with_two_running_jobs_then_restart_resumes_both(tmp_path: Path) -> None:
    data = tmp_path / "data"
    first = ServerProcess.start(data, env=ENV)
    try:
        ids = [first.client.post("/api/jobs", json={"config": long_job(seed=s)}).json()["id"] for s in (0, 1)]  # fmt: skip
        for i in ids:
            wait_step(first.client, i, 100, timeout=150)
        jobs = [job_of(first.client, i) for i in ids]
        assert [j["state"] for j in jobs] == ["running", "running"]
        pids = [j["pid"] for j in jobs]
        assert all(pid_alive(p) for p in pids)
        first.process.send_signal(signal.SIGKILL)
        first.process.wait(10)
    finally:
        first.stop()

    # no orphans: both trainers got SIGTERM when their parent died, checkpointed, exited
    wait_for(lambda: not any(pid_alive(p) for p in pids), 40, "the trainers to exit")
    second = ServerProcess.start(data, env=ENV)
    try:
        c = second.client
        runs = {j["id"]: j["run_id"] for j in jobs}
        before = {i: _steps(c, runs[i]) for i in ids}
        stopped = {i: _last_checkpoint(c, runs[i]) for i in ids}
        for i in ids:
            assert stopped[i] >= 100  # the checkpoint written on the way out
            resumed = wait_step(c, i, stopped[i] + 100, timeout=150)
            assert resumed["state"] == "running" and resumed["attempts"] == 2
            assert resumed["run_id"] == runs[i]
            log = c.get(f"/api/jobs/{i}/logs", params={"tail": 1000}).json()["lines"]
            assert any(f"resumed from checkpoints/step_{stopped[i]}.pt" in line for line in log)
            after = _steps(c, runs[i])
            assert after[: len(before[i])] == before[i]  # every point of attempt 1 kept
            assert min(after[len(before[i]) :]) > stopped[i]  # attempt 2 continued from there
        assert c.get("/api/runs").json()["count"] == 2  # no run duplicated
        assert c.get("/api/jobs").json()["count"] == 2
        for i in ids:
            c.post(f"/api/jobs/{i}/cancel")
        for i in ids:
            assert wait_state(c, i, ("cancelled",), timeout=30)["state"] == "cancelled"
    finally:
        second.stop()
