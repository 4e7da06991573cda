"""Run by test_jobs_ray.py::test_ray_executor inside a loopback-only network namespace (its
file name keeps pytest from collecting it otherwise): a real Ray head on 127.0.0.1, the backend
with ANYCOST_EXECUTOR=ray, jobs submitted over REST and run, cancelled and mapped by Ray."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from support.jobs import RAY_NETNS_ENV as INNER
from support.jobs import job_of, long_job, tiny, wait_for, wait_state, wait_step
from support.patience import patient

DASHBOARD_PORT = 8266
GCS_PORT = 6380  # below Ray's worker port range (10002–19999)


@pytest.fixture
def ray_head(tmp_path: Path) -> Iterator[str]:
    if not os.environ.get(INNER):
        pytest.skip("run by test_ray_executor inside a loopback-only network namespace")
    ray = [sys.executable, "-m", "ray.scripts.scripts"]
    temp = Path("/tmp") / f"ray-{os.getpid()}"  # short: Ray's socket paths have a length limit
    start = subprocess.run(
        [*ray, "start", "--head", "--node-ip-address", "127.0.0.1", "--port", str(GCS_PORT),
         "--dashboard-host", "127.0.0.1", "--dashboard-port", str(DASHBOARD_PORT),
         "--num-cpus", "2", "--num-gpus", "0", "--disable-usage-stats", "--temp-dir", str(temp)],
        capture_output=True, text=True, timeout=patient(180),
    )  # fmt: skip
    if start.returncode != 0:
        pytest.skip(f"`ray start --head` failed: {(start.stdout + start.stderr)[-800:]}")
    try:
        yield f"http://127.0.0.1:{DASHBOARD_PORT}"
    finally:
        subprocess.run([*ray, "stop", "--force"], capture_output=True, timeout=patient(120))
        shutil.rmtree(temp, ignore_errors=True)


def test_ray_jobs_inside_namespace(ray_head: str, make_client: Callable[..., TestClient]) -> None:
    from ray.job_submission import JobStatus, JobSubmissionClient

    # A grace of 8 s: the trainer checkpoints on SIGTERM in well under a second, and a job Ray
    # holds PENDING is recorded cancelled only when the grace has passed (the last step below).
    client = make_client(
        executor="ray", ray_address=ray_head, ray_python=sys.executable, max_jobs=3,
        cancel_grace=8.0,
    )  # fmt: skip
    ray = JobSubmissionClient(ray_head)

    # Three jobs at once. Two fit the head's 2 CPUs (one each): one to succeed, one to cancel;
    # each waits seconds on Ray's job driver and the trainer's imports, so side by side they
    # overlap. The third asks for more than the head has: 3 actors + the learner need 4 CPUs, so
    # Ray holds it PENDING (our job stays "running": it is the cluster's to place) while the
    # other two run — beside them, not after them, since it would only wait.
    job = client.post("/api/jobs", json={"config": tiny()}).json()
    job_to_cancel = client.post("/api/jobs", json={"config": long_job()}).json()
    big = client.post("/api/jobs", json={"config": long_job(actors=3)}).json()
    big_sid = wait_for(lambda: job_of(client, big["id"])["external_id"], 60, "the Ray submission")
    big_submitted = time.monotonic()

    # 5 s on, Ray still holds the big job PENDING, and cancel works on it: it is recorded
    # cancelled once the grace has passed (checked last: the grace runs beside the other jobs)
    time.sleep(max(0.0, 5 - (time.monotonic() - big_submitted)))
    assert ray.get_job_status(big_sid) == JobStatus.PENDING
    assert job_of(client, big["id"])["state"] == "running"
    client.post(f"/api/jobs/{big['id']}/cancel")

    # the tiny job runs on the cluster to succeeded, its metrics in the store, its log copied
    done = wait_state(client, job["id"], ("succeeded", "failed", "cancelled"), timeout=200)
    logs = client.get(f"/api/jobs/{job['id']}/logs", params={"tail": 50}).json()["lines"]
    assert done["state"] == "succeeded", logs
    assert done["executor"] == "ray" and done["external_id"].startswith(f"anycost-job{job['id']}-")
    assert ray.get_job_status(done["external_id"]) == JobStatus.SUCCEEDED
    info = ray.get_job_info(done["external_id"])
    assert info.metadata["anycost_run"] == str(job["run_id"]) and "--run-id" in info.entrypoint
    assert "sqlite" not in info.entrypoint  # the tracking URI travels in the job's env
    assert "succeeded at step 300" in logs
    run = client.get(f"/api/runs/{job['run_id']}").json()
    assert run["status"] == "succeeded" and run["summary"]["eval/reward"]["step"] == 300

    # cancel maps onto stop_job: SIGTERM, the trainer checkpoints, the Ray job ends STOPPED
    job = job_to_cancel
    wait_step(client, job["id"], 100, timeout=200)
    client.post(f"/api/jobs/{job['id']}/cancel")
    ended = wait_state(client, job["id"], ("cancelled", "failed", "succeeded"), timeout=40)
    assert ended["state"] == "cancelled", ended
    assert ray.get_job_status(ended["external_id"]) == JobStatus.STOPPED
    arts = client.get(f"/api/runs/{job['run_id']}/artifacts", params={"kind": "checkpoint"})
    assert arts.json()["data"], "the checkpoint written on SIGTERM"
    assert max(a["step"] for a in arts.json()["data"]) >= job_of(client, job["id"])["progress"]["steps_done"]  # fmt: skip

    assert (
        wait_state(client, big["id"], ("cancelled", "failed"), timeout=60)["state"] == "cancelled"
    )
