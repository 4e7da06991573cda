"""The tracking client over HTTP against a real server: the contract between storage.tracker
and the API (runs, params, metrics, events, artifacts, status) holds end to end."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import httpx

from storage.tracker import Tracker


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
