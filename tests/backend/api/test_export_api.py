"""CSV exports: the runs table with params and latest metrics, and a full-resolution series."""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from typing import Any

from fastapi.testclient import TestClient

MakeRun = Callable[..., dict[str, Any]]


def read_csv(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def test_runs_csv_has_params_and_latest_metrics(client: TestClient, make_run: MakeRun) -> None:
    a = make_run(name="alpha-small", config={"alpha": 0.001}, tags=["x", "y"])
    b = make_run(name="constrained", config={"bound": 0.9}, status="running")
    client.post(
        f"/api/runs/{a['id']}/metrics", json={"eval/reward": {"step": [1, 2], "value": [0.3, 0.7]}}
    )
    r = client.get("/api/runs.csv")
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/csv")
    assert "attachment" in r.headers["content-disposition"]
    rows = {row["name"]: row for row in read_csv(r.text)}
    assert rows["alpha-small"]["param.alpha"] == "0.001"
    assert rows["alpha-small"]["metric.eval/reward"] == "0.7"
    assert rows["alpha-small"]["tags"] == "x;y"
    assert rows["constrained"]["param.bound"] == "0.9" and rows["constrained"]["param.alpha"] == ""
    # same filters as GET /api/runs
    filtered = read_csv(client.get("/api/runs.csv", params={"status": "running"}).text)
    assert [row["id"] for row in filtered] == [str(b["id"])]


def test_series_csv_is_full_resolution(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    n = 5000
    client.post(f"/api/runs/{rid}/metrics", json={
        "eval/reward": {"step": list(range(n)), "value": [i / n for i in range(n)]},
        "train/cost": {"step": [0], "value": [2.5]},
    })  # fmt: skip
    rows = read_csv(client.get(f"/api/runs/{rid}/metrics.csv").text)
    assert len(rows) == n + 1
    reward = [r for r in rows if r["key"] == "eval/reward"]
    assert [int(r["step"]) for r in reward] == list(range(n))
    assert float(reward[-1]["value"]) == (n - 1) / n
    only = read_csv(client.get(f"/api/runs/{rid}/metrics.csv", params={"keys": "train/cost"}).text)
    assert [(r["key"], r["value"]) for r in only] == [("train/cost", "2.5")]
    assert client.get("/api/runs/999/metrics.csv").status_code == 404
