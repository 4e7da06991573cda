"""Jobs run end to end by the local executor: real `python -m trainer` processes writing to a
real SQLite store, driven over the REST API."""

from __future__ import annotations

import json
import subprocess
from collections.abc import Callable
from datetime import datetime

import pytest
from fastapi.testclient import TestClient
from support.jobs import job_of, long_job, tiny, wait_for, wait_state, wait_step
from support.paths import REPO

pytestmark = pytest.mark.slow  # the scheduler starts real trainer processes


def _series(client: TestClient, run_id: int, key: str) -> dict:
    r = client.get(f"/api/runs/{run_id}/metrics", params={"keys": key, "max_points": 100_000})
    return r.json()["series"].get(key, {"step": [], "value": []})


def _sse(lines) -> list[tuple[str, dict]]:
    """(event, data) pairs of a finite SSE stream."""
    out, event = [], None
    for line in lines:
        if line.startswith("event:"):
            event = line.split(":", 1)[1].strip()
        elif line.startswith("data:"):
            out.append((event, json.loads(line.split(":", 1)[1])))
    return out


def _checkpoints(client: TestClient, run_id: int) -> list[int]:
    arts = client.get(f"/api/runs/{run_id}/artifacts", params={"kind": "checkpoint"}).json()
    return [a["step"] for a in arts["data"]]


def test_tiny_job_runs_to_succeeded_with_metrics_and_log(client: TestClient) -> None:
    job = client.post("/api/jobs", json={"config": tiny()}).json()
    done = wait_state(client, job["id"], ("succeeded", "failed", "cancelled"), timeout=150)
    assert done["state"] == "succeeded", client.get(f"/api/jobs/{job['id']}/logs").json()
    assert done["exit_code"] == 0 and done["error"] is None and done["attempts"] == 1
    assert done["progress"]["steps_done"] == 300 and done["progress"]["fraction"] == 1.0

    run = client.get(f"/api/runs/{job['run_id']}").json()
    assert run["status"] == "succeeded"
    assert run["summary"]["eval/reward"]["step"] == 300  # the final evaluation was stored
    assert sorted(set(_series(client, job["run_id"], "env/steps_per_s")["step"])) == [100, 200, 300]
    assert 300 in _checkpoints(client, job["run_id"])
    # where it came from (the checkout the server runs in) and what it used
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True)
    prov = {k: v for k, v in run["params"].items() if k.startswith("provenance.")}
    assert prov["provenance.git_commit"] == head.stdout.strip()
    assert "-m trainer" in prov["provenance.command"] and "--run-id" in prov["provenance.command"]
    assert prov["provenance.torch"] and prov["provenance.mujoco"] and prov["provenance.host"]
    assert run["summary"]["sys/rss_mb"]["latest"] > 50 and "sys/cpu_percent" in run["summary"]

    logs = client.get(f"/api/jobs/{job['id']}/logs", params={"tail": 3}).json()
    assert len(logs["lines"]) == 3 and logs["lines"][-1] == "succeeded at step 300"
    arts = client.get(f"/api/runs/{job['run_id']}/artifacts", params={"kind": "log"}).json()
    assert [a["path"] for a in arts["data"]] == [logs["path"]]
    assert arts["data"][0]["size"] > 0

    # the live log stream of an ended job: its tail, then `end` with the outcome
    with client.stream("GET", f"/api/jobs/{job['id']}/logs/stream", params={"tail": 2}) as r:
        events = _sse(r.iter_lines())
    assert events[0][0] == "log" and events[0][1]["lines"][-1] == "succeeded at step 300"
    assert len(events[0][1]["lines"]) == 2
    assert events[-1] == ("end", {"state": "succeeded", "exit_code": 0, "error": None})


def test_sweep_of_four_respects_the_concurrency_limit(
    make_client: Callable[..., TestClient],
) -> None:
    client = make_client(max_jobs=2)
    sweep = client.post(
        "/api/sweeps", json={"base": tiny(steps=200), "grid": {"seed": [0, 1, 2, 3]}}
    ).json()
    ids = [j["id"] for j in sweep["jobs"]]
    seen_running = []

    def all_ended() -> bool:
        # One listing, so one consistent read: four GETs one after another can see a job that
        # has just ended as running and, a moment later, the job that took its slot.
        r = client.get("/api/jobs", params={"sweep_id": sweep["id"]})
        states = [j["state"] for j in r.json()["data"]]
        assert len(states) == 4, r.text
        seen_running.append(states.count("running"))
        return all(s in ("succeeded", "failed", "cancelled") for s in states)

    wait_for(all_ended, timeout=280, what="the sweep's four jobs to end", every=0.5)
    jobs = [job_of(client, i) for i in ids]
    assert [j["state"] for j in jobs] == ["succeeded"] * 4
    assert max(seen_running) == 2  # the limit was used, and never exceeded
    # …also by the recorded start and end times: never more than 2 attempts overlapped
    spans = [(datetime.fromisoformat(j["started_at"]), datetime.fromisoformat(j["ended_at"])) for j in jobs]  # fmt: skip
    for start, _ in spans:
        assert sum(s <= start < e for s, e in spans) <= 2
    assert client.get(f"/api/sweeps/{sweep['id']}").json()["states"] == {"succeeded": 4}


def test_cancel_checkpoints_within_the_grace_period_and_retry_resumes(
    client: TestClient,
) -> None:
    job = client.post("/api/jobs", json={"config": long_job()}).json()
    wait_step(client, job["id"], 150, timeout=120)

    r = client.post(f"/api/jobs/{job['id']}/cancel")
    assert r.status_code == 200 and r.json()["state"] in ("cancelling", "cancelled")
    ended = wait_state(client, job["id"], ("cancelled", "failed", "succeeded"), timeout=25)
    # No SIGKILL was needed: a trainer killed after the grace period ends with an error saying so
    # and no exit code 0 (a wall-time bound here would measure the machine's load).
    assert ended["state"] == "cancelled" and ended["exit_code"] == 0 and ended["error"] is None
    assert client.get(f"/api/runs/{job['run_id']}").json()["status"] == "cancelled"
    stopped_at = max(_checkpoints(client, job["run_id"]))  # the checkpoint written on SIGTERM
    assert stopped_at >= ended["progress"]["steps_done"] >= 150
    assert client.post(f"/api/jobs/{job['id']}/cancel").status_code == 409  # already ended

    r = client.post(f"/api/jobs/{job['id']}/retry")
    assert r.status_code == 200 and r.json()["state"] == "queued"
    resumed = wait_step(client, job["id"], stopped_at + 100, timeout=120)
    assert resumed["attempts"] == 2 and resumed["run_id"] == job["run_id"]
    log = client.get(f"/api/jobs/{job['id']}/logs", params={"tail": 1000}).json()["lines"]
    resumed_line = f"resumed from checkpoints/step_{stopped_at}.pt at step {stopped_at}"
    assert any(line.startswith(resumed_line) for line in log), log
    # the checkpoint of a cancel carries the replay: attempt 2 learns on without refilling it
    assert any(line.endswith(f"replay of {stopped_at} transitions restored") for line in log), log
    steps = _series(client, job["run_id"], "env/steps_per_s")["step"]
    assert min(steps) == 50 and max(steps) > stopped_at  # first attempt's points kept
    assert steps.count(100) == 1  # the second attempt continued, it did not start over
    assert client.get("/api/runs").json()["count"] == 1
    client.post(f"/api/jobs/{job['id']}/cancel")
    wait_state(client, job["id"], ("cancelled",), timeout=25)
