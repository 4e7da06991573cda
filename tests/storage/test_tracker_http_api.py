"""The tracking client over HTTP against a real server: the contract between storage.tracker
and the API (runs, params, metrics, events, artifacts, status) holds end to end. (That the app
serves every path of storage/protocol.py is checked in tests/backend/api/test_protocol_api.py.)"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import httpx
import orjson
import pytest

from storage.tracker import Tracker

pytestmark = pytest.mark.slow  # a real `anycost serve` per test


def test_tracker_round_trip_over_http(live_server: Any, tmp_path: Path) -> None:
    url = live_server.url
    ckpt = tmp_path / "step_100.pt"
    ckpt.write_bytes(b"weights")
    tr = Tracker.from_uri(url, data_dir=str(tmp_path / "client"))
    rid = tr.start_run(
        name="http-run", experiment="e2e", config={"alpha": 0.01}, task="cartpole-swingup",
        method="penalty", seed=3, tags=("smoke",),
    )  # fmt: skip
    tr.log_params({"mpo": {"epsilon": 0.1}})
    for step in range(0, 500, 10):
        tr.log_metrics({"eval/reward": step / 500, "train/cost": float("nan")}, step=step)
    tr.log_event("eval", {"episodes": 2}, step=490)
    tr.log_artifact(str(ckpt), kind="checkpoint", step=100, name="checkpoints/step_100.pt")
    tr.set_status("succeeded")
    tr.close()

    run = httpx.get(f"{url}/api/runs/{rid}").json()
    assert run["status"] == "succeeded" and run["tags"] == ["smoke"]
    assert run["params"]["alpha"] == "0.01" and run["params"]["mpo.epsilon"] == "0.1"
    assert run["summary"]["eval/reward"]["count"] == 50
    series = httpx.get(f"{url}/api/runs/{rid}/metrics", params={"keys": "train/cost"}).json()
    assert set(series["series"]["train/cost"]["value"]) == {"nan"}
    events = httpx.get(f"{url}/api/runs/{rid}/events", params={"kind": "eval"}).json()["data"]
    assert events[0]["payload"] == {"episodes": 2}
    art = httpx.get(f"{url}/api/runs/{rid}/artifacts").json()["data"][0]
    assert art["path"] == "checkpoints/step_100.pt" and art["kind"] == "checkpoint"
    body = httpx.get(f"{url}/api/runs/{rid}/files/checkpoints/step_100.pt").content
    assert body == b"weights"


def test_rewind_over_http_drops_what_a_dead_attempt_left_spilled_or_stored(
    live_server: Any, tmp_path: Path
) -> None:
    """A resumed trainer with an http:// tracking URI: its rewind first sends the batches the dead
    attempt had spilled to disk (server unreachable), then drops every point after the step."""
    url = live_server.url
    client_dir = tmp_path / "client"
    first = Tracker.from_uri(url, data_dir=str(client_dir))
    rid = first.start_run(name="resumed")
    for step in range(0, 60, 10):
        first.log_metrics({"train/loss": step / 100}, step=step)
    first.close()  # steps 0..50 stored
    spill = client_dir / "spill" / f"run-{rid}-99999.jsonl"  # what a dead attempt left unsent
    spill.parent.mkdir(parents=True, exist_ok=True)
    points = {"train/loss": {"step": [60, 70], "value": [0.6, 0.7], "wall_time": [1.0, 2.0]}}
    spill.write_bytes(orjson.dumps({"batch_id": "dead-attempt-1", "points": points}) + b"\n")

    again = Tracker.from_uri(url, data_dir=str(client_dir))
    again.start_run(run_id=rid)  # replays the spill file
    assert again.rewind(40) == 3  # 50 (stored), 60 and 70 (spilled, sent first, then dropped)
    for step in (50, 60):
        again.log_metrics({"train/loss": 1 + step / 100}, step=step)
    again.close()
    got = httpx.get(f"{url}/api/runs/{rid}/metrics", params={"max_points": 1000}).json()
    assert got["series"]["train/loss"]["step"] == [0, 10, 20, 30, 40, 50, 60]
    assert got["series"]["train/loss"]["value"][-2:] == [1.5, 1.6]
    assert not spill.exists()
    summary = httpx.get(f"{url}/api/runs/{rid}/metrics/summary").json()["train/loss"]
    assert (summary["count"], summary["step"], summary["latest"]) == (7, 60, 1.6)


def test_rewind_route_refuses_bad_input(live_server: Any) -> None:
    url = live_server.url
    rid = httpx.post(f"{url}/api/runs", json={}).json()["id"]
    for bad in ({"after_step": -2}, {"after_step": 2**63}, {"after_step": "x"}, {}):
        r = httpx.post(f"{url}/api/runs/{rid}/metrics/rewind", json=bad)
        assert r.status_code == 422, (bad, r.text)
        assert r.json()["detail"][0]["loc"][-1] == "after_step"
    r = httpx.post(f"{url}/api/runs/{rid + 1000}/metrics/rewind", json={"after_step": 0})
    assert r.status_code == 404
