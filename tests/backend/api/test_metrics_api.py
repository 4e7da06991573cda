"""Metrics over HTTP: columnar and row batches, non-finite values, downsampled and incremental
reads, all-or-nothing batches, the size limit, idempotent retries, several runs at once."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

from fastapi.testclient import TestClient
from support.server import local_client

from backend.main import create_app
from backend.settings import Settings
from storage import MAX_BATCH_POINTS

MakeRun = Callable[..., dict[str, Any]]


def write(client: TestClient, run_id: int, body: Any, **kwargs: Any):
    return client.post(f"/api/runs/{run_id}/metrics", json=body, **kwargs)


def series(client: TestClient, run_id: int, **query: Any) -> dict[str, Any]:
    r = client.get(f"/api/runs/{run_id}/metrics", params=query)
    assert r.status_code == 200, r.text
    assert r.json()["run_id"] == run_id
    return r.json()["series"]


def test_columnar_write_and_read(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    batch = {
        "eval/reward": {
            "step": [0, 10, 20],
            "value": [0.1, 0.5, 0.9],
            "wall_time": [1.0, 2.0, 3.0],
        },
        "train/penalty": {"step": [0, 10], "value": [3.0, 2.5]},
    }
    r = write(client, rid, batch)
    assert r.status_code == 200 and r.json() == {"written": 5}
    got = series(client, rid)
    assert got["eval/reward"]["step"] == [0, 10, 20]
    assert got["eval/reward"]["value"] == [0.1, 0.5, 0.9]
    assert got["eval/reward"]["wall_time"] == [1.0, 2.0, 3.0]
    assert got["train/penalty"]["count"] == 2
    assert list(series(client, rid, keys="train/penalty")) == ["train/penalty"]
    keys = client.get(f"/api/runs/{rid}/metric-keys").json()["data"]
    assert keys == ["eval/reward", "train/penalty"]


def test_row_write_and_summary(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    rows = [{"key": "critic/q", "step": s, "value": v} for s, v in [(1, 4.0), (2, -1.0), (3, 2.0)]]
    assert write(client, rid, rows).json() == {"written": 3}
    assert series(client, rid)["critic/q"]["value"] == [4.0, -1.0, 2.0]
    summary = client.get(f"/api/runs/{rid}/metrics/summary").json()["critic/q"]
    assert summary["latest"] == 2.0 and summary["step"] == 3
    assert summary["min"] == -1.0 and summary["max"] == 4.0


def test_nan_and_inf_round_trip(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    batch = {"lagrange/lambda": {"step": [1, 2, 3, 4], "value": [1.5, "nan", "inf", "-inf"]}}
    assert write(client, rid, batch).json() == {"written": 4}
    # Python's json module writes bare NaN/Infinity; the server accepts that too.
    raw = json.dumps({"lagrange/lambda": {"step": [5], "value": [math.nan]}})
    r = client.post(
        f"/api/runs/{rid}/metrics", content=raw, headers={"content-type": "application/json"}
    )
    assert r.json() == {"written": 1}
    assert series(client, rid)["lagrange/lambda"]["value"] == [1.5, "nan", "inf", "-inf", "nan"]
    csv_values = client.get(f"/api/runs/{rid}/metrics.csv").text.splitlines()[1:]
    assert [line.split(",")[2] for line in csv_values] == ["1.5", "nan", "inf", "-inf", "nan"]


def test_downsampled_read_keeps_ends_and_extremes(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    n = 20_000
    values = [math.sin(i / 300) for i in range(n)]
    values[12_345] = 50.0  # a spike a chart must not lose
    write(client, rid, {"eval/reward": {"step": list(range(n)), "value": values}})
    s = series(client, rid, max_points=200)["eval/reward"]
    assert s["downsampled"] is True and s["count"] == n
    assert 100 <= len(s["step"]) <= 200
    assert s["step"][0] == 0 and s["step"][-1] == n - 1
    assert 50.0 in s["value"] and 12_345 in s["step"]
    assert s["step"] == sorted(s["step"])
    full = series(client, rid, max_points=n)["eval/reward"]
    assert full["downsampled"] is False and len(full["step"]) == n


def test_after_step_returns_only_newer_points(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    write(client, rid, {"k": {"step": [1, 2, 3], "value": [1, 2, 3]}})
    write(client, rid, {"k": {"step": [4, 5], "value": [4, 5]}})
    assert series(client, rid, after_step=3)["k"]["step"] == [4, 5]
    assert series(client, rid, after_step=5) == {}


def test_rejected_batch_writes_nothing_and_names_the_field(
    client: TestClient, make_run: MakeRun
) -> None:
    rid = make_run()["id"]
    batch = {
        "good": {"step": [1, 2], "value": [1.0, 2.0]},
        "bad": {"step": [1, 2, 3], "value": [1, 2, "x"]},
    }
    r = write(client, rid, batch)
    assert r.status_code == 422
    err = r.json()["detail"][0]
    assert err["loc"] == ["body", "bad.value[2]"]
    assert "number" in err["msg"]
    assert series(client, rid) == {}
    assert client.get(f"/api/runs/{rid}/metrics/summary").json() == {}
    rows = [{"key": "k", "step": 1, "value": 1.0}, {"key": "k", "step": -3, "value": 1.0}]
    r = write(client, rid, rows)
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "[1].step"]
    bad_json = client.post(
        f"/api/runs/{rid}/metrics",
        content=b"{not json",
        headers={"content-type": "application/json"},
    )
    assert bad_json.status_code == 422 and bad_json.json()["detail"][0]["loc"] == ["body"]
    assert series(client, rid) == {}


def test_oversized_batch_is_413_naming_the_limit(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    n = MAX_BATCH_POINTS + 1
    r = write(client, rid, {"k": {"step": list(range(n)), "value": [0.0] * n}})
    assert r.status_code == 413
    assert str(MAX_BATCH_POINTS) in r.json()["detail"]
    assert series(client, rid) == {}
    # exactly at the limit is fine
    n = MAX_BATCH_POINTS
    r = write(client, rid, {"k": {"step": list(range(n)), "value": [0.0] * n}})
    assert r.json() == {"written": n}


def test_oversized_body_is_413_naming_the_byte_limit(settings: Settings) -> None:
    small = settings.model_copy(update={"max_body_bytes": 2048})
    with local_client(create_app(small)) as c:
        rid = c.post("/api/runs", json={}).json()["id"]
        r = write(c, rid, {"k": {"step": list(range(1000)), "value": [1.5] * 1000}})
        assert r.status_code == 413 and "2048 bytes" in r.json()["detail"]
        assert c.get(f"/api/runs/{rid}/metrics").json()["series"] == {}


def test_unknown_run_is_404(client: TestClient) -> None:
    r = client.post("/api/runs/4242/metrics", json={"k": {"step": [1], "value": [1.0]}})
    assert r.status_code == 404 and "4242" in r.json()["detail"]
    assert client.get("/api/runs/4242/metrics").status_code == 404
    assert client.get("/api/runs/4242/metrics/summary").status_code == 404
    assert client.get("/api/metrics", params={"run_ids": "4242"}).status_code == 404


def test_idempotency_key_makes_a_retry_a_no_op(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    batch = {"k": {"step": [1, 2], "value": [1.0, 2.0]}}
    headers = {"Idempotency-Key": "6f1c2a4e-batch-1"}
    first, retry = (write(client, rid, batch, headers=headers).json() for _ in range(2))
    assert first == {"written": 2} and retry == {"written": 0}
    assert series(client, rid)["k"]["count"] == 2
    long_key = {"Idempotency-Key": "x" * 65}
    r = write(client, rid, batch, headers=long_key)
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["header", "idempotency-key"]


def test_several_runs_at_once(client: TestClient, make_run: MakeRun) -> None:
    a, b = make_run()["id"], make_run()["id"]
    write(client, a, {"k": {"step": [1], "value": [1.0]}})
    write(client, b, {"k": {"step": [1, 2], "value": [2.0, 3.0]}})
    r = client.get("/api/metrics", params={"run_ids": f"{a},{b}", "keys": "k"})
    runs = r.json()["runs"]
    assert runs[str(a)]["k"]["value"] == [1.0] and runs[str(b)]["k"]["value"] == [2.0, 3.0]
    bad = client.get("/api/metrics", params={"run_ids": f"{a},zwei"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["query", "run_ids"]
    assert client.get("/api/metrics").status_code == 422


def test_read_query_validation(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    for query, field in [({"x": "epoch"}, "x"), ({"max_points": 1}, "max_points"),
                         ({"after_step": "late"}, "after_step")]:  # fmt: skip
        r = client.get(f"/api/runs/{rid}/metrics", params=query)
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", field]
    write(client, rid, {"k": {"step": [1, 2], "value": [1.0, 2.0]}})
    by_time = series(client, rid, x="wall_time")
    assert by_time["k"]["step"] == [1, 2]
