"""Runs: create, read, filter (status, tag, task, method, params, text), patch, delete."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fastapi.testclient import TestClient

MakeRun = Callable[..., dict[str, Any]]


def ids(client: TestClient, **query: Any) -> list[int]:
    r = client.get("/api/runs", params=query)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["count"] >= len(body["data"])
    return sorted(run["id"] for run in body["data"])


def test_create_and_get_run(client: TestClient, make_run: MakeRun) -> None:
    run = make_run(name="swingup", config={"alpha": 0.001, "mpo": {"epsilon": 0.1}}, tags=["a"])
    assert run["status"] == "queued" and run["name"] == "swingup"
    got = client.get(f"/api/runs/{run['id']}").json()
    assert got["config"] == {"alpha": 0.001, "mpo": {"epsilon": 0.1}}
    assert got["params"] == {"alpha": "0.001", "mpo.epsilon": "0.1"}
    assert got["summary"] == {}
    assert client.get("/api/experiments").json()["data"][0]["name"] == "default"
    assert got["experiment"] == "default"  # the run page names it


def test_unknown_run_is_404(client: TestClient) -> None:
    for method, path in [("get", "/api/runs/999"), ("delete", "/api/runs/999"),
                         ("patch", "/api/runs/999"), ("get", "/api/runs/999/params")]:  # fmt: skip
        r = client.request(method, path, json={} if method == "patch" else None)
        assert r.status_code == 404, (method, path, r.text)
        assert "999" in r.json()["detail"]


def test_wrong_types_name_the_field(client: TestClient) -> None:
    r = client.post("/api/runs", json={"seed": "zero", "tags": "not-a-list"})
    assert r.status_code == 422
    locs = {tuple(e["loc"]) for e in r.json()["detail"]}
    assert ("body", "seed") in locs and ("body", "tags") in locs
    r = client.post("/api/runs", json={"status": "exploded"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "status"]


def test_filters(client: TestClient, make_run: MakeRun) -> None:
    a = make_run(config={"alpha": 0.001}, tags=["sweep"], method="penalty")
    b = make_run(config={"alpha": 0.0003}, tags=["sweep", "best"], method="penalty")
    c = make_run(task="humanoid-stand", status="running", notes="long run")
    assert ids(client, status="running") == [c["id"]]
    assert ids(client, status="queued,running") == sorted([a["id"], b["id"], c["id"]])
    assert ids(client, tag="best") == [b["id"]]
    assert ids(client, tag="sweep") == sorted([a["id"], b["id"]])
    assert ids(client, task="humanoid-stand") == [c["id"]]
    assert ids(client, method="penalty") == sorted([a["id"], b["id"]])
    assert ids(client, **{"param.alpha": "0.001"}) == [a["id"]]
    assert ids(client, **{"param.alpha": "0.001", "tag": "best"}) == []
    assert ids(client, q="long") == [c["id"]]
    page = client.get("/api/runs", params={"limit": 2, "order_by": "id"}).json()
    assert page["count"] == 3 and [r["id"] for r in page["data"]] == [a["id"], b["id"]]


def test_bad_filters_name_the_query_field(client: TestClient) -> None:
    for query, field in [({"status": "done"}, "status"), ({"order_by": "colour"}, "order_by"),
                         ({"limit": 0}, "limit"), ({"experiment_id": "x"}, "experiment_id")]:  # fmt: skip
        r = client.get("/api/runs", params=query)
        assert r.status_code == 422, query
        assert r.json()["detail"][0]["loc"] == ["query", field]


def test_list_includes_latest_metrics(client: TestClient, make_run: MakeRun) -> None:
    run = make_run()
    client.post(
        f"/api/runs/{run['id']}/metrics",
        json={"eval/reward": {"step": [1, 5], "value": [0.2, 0.8]}},
    )
    listed = client.get("/api/runs").json()["data"][0]
    assert listed["summary"]["eval/reward"]["latest"] == 0.8
    assert listed["summary"]["eval/reward"]["step"] == 5


def test_a_list_can_carry_only_the_columns_it_shows(client: TestClient, make_run: MakeRun) -> None:
    """The Runs page asks for its columns' keys only (a trainer run has ~75): the summaries hold
    just those, while the page still learns every key its runs have and each run's last step."""
    a, b = make_run(), make_run()
    client.post(f"/api/runs/{a['id']}/metrics", json={
        "eval/reward": {"step": [10], "value": [0.5]},
        "learner/loss": {"step": [10, 40], "value": [3.0, 2.0]},
    })  # fmt: skip
    client.post(f"/api/runs/{b['id']}/metrics", json={"sys/rss_mb": {"step": [7], "value": [9]}})

    body = client.get("/api/runs", params={"summary_keys": "eval/reward,eval/penalty"}).json()
    by_id = {r["id"]: r for r in body["data"]}
    assert list(by_id[a["id"]]["summary"]) == ["eval/reward"]
    assert by_id[a["id"]]["summary"]["eval/reward"]["latest"] == 0.5
    assert by_id[b["id"]]["summary"] == {}
    assert body["metric_keys"] == ["eval/reward", "learner/loss", "sys/rss_mb"]
    assert by_id[a["id"]]["last_step"] == 40 and by_id[b["id"]]["last_step"] == 7

    none = client.get("/api/runs", params={"summary_keys": ","}).json()
    assert all(r["summary"] == {} for r in none["data"]) and len(none["metric_keys"]) == 3
    full = client.get("/api/runs").json()  # without the parameter: every key, as before
    assert set({r["id"]: r for r in full["data"]}[a["id"]]["summary"]) == {
        "eval/reward", "learner/loss"
    }  # fmt: skip
    too_long = client.get("/api/runs", params={"summary_keys": "k," * 1500})
    assert too_long.status_code == 422 and "summary_keys" in too_long.text


def test_patch_tags_notes_and_status(client: TestClient, make_run: MakeRun) -> None:
    run = make_run()
    r = client.patch(f"/api/runs/{run['id']}", json={"tags": ["keep"], "notes": "good seed"})
    assert r.status_code == 200
    assert r.json()["tags"] == ["keep"] and r.json()["notes"] == "good seed"
    r = client.patch(f"/api/runs/{run['id']}", json={"status": "running"})
    assert r.json()["status"] == "running" and r.json()["started_at"]
    r = client.patch(f"/api/runs/{run['id']}", json={"status": "succeeded"})
    assert r.json()["ended_at"]
    assert client.get(f"/api/runs/{run['id']}").json()["tags"] == ["keep"]


def test_params_are_merged(client: TestClient, make_run: MakeRun) -> None:
    run = make_run(config={"alpha": 0.1})
    r = client.post(f"/api/runs/{run['id']}/params", json={"params": {"critic": {"lr": 3e-4}}})
    assert r.status_code == 200
    assert r.json()["params"] == {"alpha": "0.1", "critic.lr": "0.0003"}


def test_delete_removes_metrics_and_files(client: TestClient, make_run: MakeRun, settings) -> None:
    run = make_run()
    rid = run["id"]
    client.post(f"/api/runs/{rid}/metrics", json={"a": {"step": [1], "value": [1.0]}})
    client.post(
        f"/api/runs/{rid}/artifacts", files={"file": ("x.txt", b"hi")}, data={"kind": "note"}
    )
    run_dir = settings.data_dir / "runs" / str(rid)
    assert run_dir.exists()
    assert client.delete(f"/api/runs/{rid}").status_code == 204
    assert client.get(f"/api/runs/{rid}").status_code == 404
    assert not run_dir.exists()
    assert ids(client) == []


def test_filter_by_run_ids(client: TestClient, make_run: MakeRun) -> None:
    a, _, c = (make_run(name=f"r{i}")["id"] for i in range(3))
    assert ids(client, run_ids=f"{a},{c}") == sorted([a, c])
    bad = client.get("/api/runs", params={"run_ids": "1,x"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["query", "run_ids"]


def test_filter_language_over_http(client: TestClient, make_run: MakeRun) -> None:
    a = make_run(config={"alpha": 0.001}, tags=["paper"])
    b = make_run(config={"alpha": 0.1}, tags=["paper"], method="penalty")
    client.post(
        f"/api/runs/{a['id']}/metrics", json={"eval/reward": {"step": [1], "value": [0.95]}}
    )
    assert ids(client, filter="params.alpha < 0.01 and metrics.eval/reward > 0.9") == [a["id"]]
    assert ids(client, filter="tags.paper and not method = constrained") == [b["id"]]
    assert ids(client, filter="  ") == sorted([a["id"], b["id"]])  # blank: no filter
    r = client.get("/api/runs", params={"filter": "params.alpha < high"})
    assert r.status_code == 422
    detail = r.json()["detail"][0]
    assert detail["loc"] == ["query", "filter"]
    assert detail["msg"] == "params.alpha < needs a number, not 'high' at column 16"
    r = client.get("/api/runs.csv", params={"filter": "seed ="})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", "filter"]
    assert client.get("/api/runs", params={"filter": "x" * 5000}).status_code == 422


def test_archived_runs_are_hidden_until_asked_for(client: TestClient, make_run: MakeRun) -> None:
    kept, old = make_run(), make_run(tags=["old"])
    r = client.patch(f"/api/runs/{old['id']}", json={"archived": True})
    assert r.status_code == 200 and r.json()["archived_at"]
    assert ids(client) == [kept["id"]]
    assert ids(client, tag="old") == []
    assert ids(client, archived="only") == [old["id"]]
    assert ids(client, archived="include") == sorted([kept["id"], old["id"]])
    assert ids(client, run_ids=str(old["id"])) == [old["id"]]  # asked for by id: shown
    assert client.get(f"/api/runs/{old['id']}").json()["archived_at"]  # its page still opens
    r = client.get("/api/runs", params={"archived": "yes"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", "archived"]
    client.patch(f"/api/runs/{old['id']}", json={"archived": False})
    assert ids(client) == sorted([kept["id"], old["id"]])


def test_order_by_a_metric_or_a_param(client: TestClient, make_run: MakeRun) -> None:
    a, b = make_run(config={"alpha": 0.1}), make_run(config={"alpha": 0.001})
    for run, reward in ((a, 0.9), (b, 0.2)):
        client.post(f"/api/runs/{run['id']}/metrics", json={"eval/reward": {"step": [1], "value": [reward]}})  # fmt: skip

    def order(by: str) -> list[int]:
        return [r["id"] for r in client.get("/api/runs", params={"order_by": by}).json()["data"]]

    assert order("metrics.eval/reward") == [b["id"], a["id"]]
    assert order("-metrics.eval/reward") == [a["id"], b["id"]]
    assert order("params.alpha") == [b["id"], a["id"]]
    r = client.get("/api/runs", params={"order_by": "colour.x"})
    assert r.status_code == 422 and "metrics.KEY or params.KEY" in r.json()["detail"][0]["msg"]


def test_facets_list_the_tasks_and_methods_runs_have(client: TestClient, make_run: MakeRun) -> None:
    make_run(task="humanoid-stand", method="penalty")
    make_run()
    old = make_run(task="old-task")
    client.patch(f"/api/runs/{old['id']}", json={"archived": True})
    assert client.get("/api/runs/facets").json() == {
        "task": ["cartpole-swingup", "humanoid-stand"], "method": ["constrained", "penalty"],
    }  # fmt: skip


def test_archived_takes_only_a_boolean(client: TestClient, make_run: MakeRun) -> None:
    run = make_run()
    for bad in (0, 1, "yes", "true"):  # found by the fuzzer: 0 was taken as false
        r = client.patch(f"/api/runs/{run['id']}", json={"archived": bad})
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "archived"]


def test_an_imported_run_keeps_its_own_start_and_end(client: TestClient) -> None:
    r = client.post("/api/runs", json={"name": "old", "status": "running",
                                       "started_at": "2023-11-14T22:13:20+00:00"})  # fmt: skip
    assert r.status_code == 201 and r.json()["started_at"].startswith("2023-11-14T22:13:20")
    run = r.json()["id"]
    for body, says in [
        ({"ended_at": "2023-11-14T22:15:00Z"}, "ended_at needs an ended status"),
        ({"status": "running", "ended_at": "2023-11-14T22:15:00Z"}, "needs an ended status"),
        ({"status": "succeeded", "ended_at": "2023-11-14T22:00:00Z"}, "before the run's started_at"),
    ]:  # fmt: skip
        bad = client.patch(f"/api/runs/{run}", json=body)
        assert bad.status_code == 422, body
        (err,) = bad.json()["detail"]
        assert err["loc"] == ["body", "ended_at"] and says in err["msg"]
    assert client.get(f"/api/runs/{run}").json()["status"] == "running"  # nothing changed
    r = client.patch(f"/api/runs/{run}", json={"status": "succeeded", "ended_at": "2023-11-14T22:15:00Z"})  # fmt: skip
    assert r.status_code == 200 and r.json()["ended_at"].startswith("2023-11-14T22:15:00")
    for bad in ("2023-11-14T22:13:20", 0, 1_700_000_000):  # no zone; numbers (the fuzzer found 0)
        r = client.post("/api/runs", json={"started_at": bad})
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "started_at"], bad
        r = client.patch(f"/api/runs/{run}", json={"status": "failed", "ended_at": bad})
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "ended_at"], bad
