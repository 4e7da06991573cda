"""`anycost sweep`, `anycost submit` and `anycost worker` as a user runs them: a server whose own
executor is off only queues; a separate `anycost worker` on the same database runs the jobs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from support.jobs import tiny, wait_for
from support.paths import REPO
from support.patience import patient
from support.server import ServerProcess

from backend.jobs.command import config_args

pytestmark = pytest.mark.slow  # `anycost serve`, `anycost worker` and their trainers


def anycost(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "backend.cli", *args], cwd=REPO, capture_output=True, text=True,
        timeout=timeout,
    )  # fmt: skip


def test_bad_requests_are_one_line_and_exit_2(tmp_path: Path) -> None:
    down = anycost("submit", "--server", "http://127.0.0.1:9", "--steps", "10")
    assert down.returncode == 1 and "cannot reach the server" in down.stderr
    assert len(down.stderr.strip().splitlines()) == 1
    bad = anycost("sweep", "--grid", "alpha")
    assert bad.returncode == 2 and "FIELD=V1,V2" in bad.stderr


def test_worker_runs_what_submit_and_sweep_queue(tmp_path: Path) -> None:
    data = tmp_path / "data"
    server = ServerProcess.start(data, env={"ANYCOST_EXECUTOR": "off"})
    worker = None
    try:
        url = server.url
        bad = anycost("submit", "--server", url, "--task", "cartpole-swingup", "--bound", "3")
        assert bad.returncode == 2
        assert bad.stderr.strip().endswith("config.bound: 3.0 lies outside the task's reward range [0.0, 1.0]")  # fmt: skip

        sweep = anycost("sweep", "--server", url, "--grid", "seed=0,1", "--grid", "alpha=1e-3,3e-4", *config_args(tiny()))  # fmt: skip
        assert sweep.returncode == 0, sweep.stderr
        # constrained ignores α: two jobs (one per seed), two combinations dropped
        assert sweep.stdout.strip() == "sweep 1: 2 jobs queued (2 combinations dropped as inapplicable or repeated)"  # fmt: skip
        queued = server.client.get("/api/jobs", params={"state": "queued"}).json()
        assert queued["count"] == 2  # nobody runs them: the server's executor is off
        for job in queued["data"]:
            server.client.post(f"/api/jobs/{job['id']}/cancel")

        log = open(tmp_path / "worker.log", "w")  # noqa: SIM115 - closed below
        worker = subprocess.Popen(
            [sys.executable, "-m", "backend.cli", "worker", "--data-dir", str(data), "--max-jobs", "1"],
            cwd=REPO, stdout=log, stderr=subprocess.STDOUT, env={**os.environ, "ANYCOST_SCHEDULER_POLL_INTERVAL": "0.3"},
        )  # fmt: skip
        wait_for(lambda: "anycost worker" in (tmp_path / "worker.log").read_text(), 30, "the worker to start")  # fmt: skip
        done = anycost(
            "submit", "--server", url, "--wait", *config_args(tiny()), timeout=patient(240)
        )
        assert done.returncode == 0, done.stdout + done.stderr
        lines = done.stdout.strip().splitlines()
        assert lines[0].startswith("job 3 queued (run 3): cartpole-swingup constrained seed 0")
        assert lines[-1] == "job 3 succeeded: step 300/300"
        job = server.client.get("/api/jobs/3").json()
        assert job["worker"].split(":")[1] == str(worker.pid)  # run by the worker process

        worker.send_signal(signal.SIGTERM)
        assert worker.wait(60) == 0
        log.close()
    finally:
        if worker is not None and worker.poll() is None:
            worker.kill()
        server.stop()
