"""Ordinary bad input is a 4xx naming the field (or a 404), never a 500, on SQLite and PostgreSQL.

Each case below was a 500 (or was stored, then broke reads for everyone): numbers past the
columns' 32/64-bit ranges, JSON nested hundreds of levels deep, NaN wall times, text longer than
its PostgreSQL column or holding a NUL, artifact paths the file system cannot hold.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
from fastapi.testclient import TestClient

from backend.settings import Settings
from storage.limits import INT32_MAX, MAX_JSON_DEPTH, max_length

MakeRun = Callable[..., dict[str, Any]]


@pytest.fixture
def settings(settings: Settings) -> Settings:
    return settings.model_copy(update={"executor": "off"})  # queue jobs, run none


def nested(depth: int) -> dict[str, Any]:
    doc: dict[str, Any] = {}
    inner = doc
    for _ in range(depth - 1):
        inner["a"] = {}
        inner = inner["a"]
    return doc


def assert_names(r, *loc: str | int) -> None:
    """A 422 in FastAPI's shape whose first error sits at `loc`."""
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][: len(loc)] == list(loc), r.text


BIG_IDS = [
    "/api/runs/99999999999999999999",
    f"/api/runs/{2**63}",
    f"/api/runs/{2**63}/metrics",
    f"/api/runs/{2**64}/artifacts",
    f"/api/jobs/{2**63}",
    f"/api/sweeps/{2**63}",
    f"/api/runs/{2**63}/events",
]


def test_ids_beyond_64_bits_are_422_naming_the_path_field(client: TestClient) -> None:
    for url in BIG_IDS:
        r = client.get(url)
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["loc"][0] == "path"


def test_ids_in_range_but_unknown_are_404(client: TestClient) -> None:
    assert client.get(f"/api/runs/{2**63 - 1}").status_code == 404
    assert client.get(f"/api/jobs/{2**31}").status_code == 404


BAD_FILTERS = [
    (f"run_ids=1,{2**64}", "run_ids"),
    ("run_ids=1,²", "run_ids"),  # a Unicode digit: str.isdigit() says yes, int() says no
    ("run_ids=" + "0" * 5000, "run_ids"),  # past int()'s 4300 digits (the fuzz found a 500)
    (f"experiment_id={2**63}", "experiment_id"),
    (f"offset={2**64}", "offset"),
    ("task=a%00b", "task"),
    ("q=%00", "q"),
    ("param.alpha=%00", "param.alpha"),
]


def test_bad_run_filters_are_422_naming_the_query_field(client: TestClient) -> None:
    for query, field in BAD_FILTERS:
        for url in ("/api/runs", "/api/runs.csv"):
            assert_names(client.get(f"{url}?{query}"), "query", field)


BAD_QUERIES = [
    (f"/api/jobs?offset={2**63}", "offset"),
    (f"/api/jobs?sweep_id={2**64}", "sweep_id"),
    ("/api/sweeps?limit=-1", "limit"),
    (f"/api/runs/1/metrics?after_step={2**64}", "after_step"),
    (f"/api/runs/1/events?after_id={2**64}", "after_id"),
    (f"/api/metrics?run_ids={2**64}", "run_ids"),
    ("/api/jobs?run_ids=" + "0" * 5000, "run_ids"),
    ("/api/jobs?run_ids=1,x", "run_ids"),
]


def test_other_query_numbers_out_of_range_are_422(client: TestClient) -> None:
    for url, field in BAD_QUERIES:
        assert_names(client.get(url), "query", field)


BAD_RUNS = [
    ({"seed": 1e20}, "seed"),
    ({"seed": INT32_MAX + 1}, "seed"),  # runs.seed is a 32-bit INTEGER on PostgreSQL
    ({"name": "n" * (max_length("runs.name") + 1)}, "name"),
    ({"task": "t" * (max_length("runs.task") + 1)}, "task"),
    ({"method": "m" * (max_length("runs.method") + 1)}, "method"),
    ({"experiment": "e" * 201}, "experiment"),
    ({"name": "a\x00b"}, "name"),
    ({"notes": "\x00"}, "notes"),
    ({"tags": ["x" * 1_000_000]}, "tags"),
    ({"tags": [str(i) for i in range(10_000)]}, "tags"),
    ({"config": nested(270)}, "config"),
    ({"config": {"k": "v\x00"}}, "config"),
    ({"config": {"p" * 300: 1}}, "config"),  # params.key is VARCHAR(250)
    ({"config": {"big": "x" * (2 << 20)}}, "config"),
]


def test_bad_run_fields_are_422_and_nothing_is_stored(client: TestClient) -> None:
    for body, field in BAD_RUNS:
        assert_names(client.post("/api/runs", json=body), "body", field)
    # a lone surrogate (valid JSON, no database stores it), sent as a careless client would
    for body, field in (
        ('{"name": "\\ud800"}', "name"),
        ('{"config": {"a": "\\udfff"}}', "config"),
    ):
        r = client.post("/api/runs", content=body, headers={"Content-Type": "application/json"})
        assert_names(r, "body", field)
    assert client.get("/api/runs").json()["count"] == 0


def test_config_at_the_depth_limit_is_stored_and_listed(client: TestClient) -> None:
    r = client.post("/api/runs", json={"config": nested(MAX_JSON_DEPTH)})
    assert r.status_code == 201, r.text
    assert client.get("/api/runs").status_code == 200
    assert client.get("/api/runs.csv").status_code == 200


def test_deep_json_anywhere_is_refused(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    deep = nested(270)
    assert_names(client.post(f"/api/runs/{rid}/params", json={"params": deep}), "body", "params")
    assert_names(
        client.post(f"/api/runs/{rid}/events", json={"kind": "x", "payload": deep}),
        "body",
        "payload",
    )
    r = client.post(
        f"/api/runs/{rid}/artifacts",
        files={"file": ("a", b"x")},
        data={"metadata": '{"a":' * 270 + "1" + "}" * 270},
    )
    assert_names(r, "body", "metadata")
    assert_names(client.post("/api/jobs", json={"config": deep}), "body", "config")
    assert_names(client.post("/api/sweeps", json={"base": deep, "grid": {}}), "body", "base")
    # 100,000 levels: past every parser's recursion limit
    body = "[" * 100_000 + "]" * 100_000
    for url in (f"/api/runs/{rid}/metrics", "/api/runs"):
        r = client.post(url, content=body, headers={"Content-Type": "application/json"})
        assert 400 <= r.status_code < 500, r.text


def test_nan_wall_time_is_422_naming_the_point(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    for body in (
        '{"k": {"step": [1], "value": [1.0], "wall_time": [NaN]}}',
        '[{"key": "k", "step": 1, "value": 1.0, "wall_time": Infinity}]',
    ):
        r = client.post(
            f"/api/runs/{rid}/metrics", content=body, headers={"Content-Type": "application/json"}
        )
        assert r.status_code == 422, r.text
        assert "wall_time" in r.json()["detail"][0]["loc"][1]
    key = "k\x00"
    r = client.post(f"/api/runs/{rid}/metrics", json={key: {"step": [1], "value": [1.0]}})
    assert r.status_code == 422, r.text
    assert client.get(f"/api/runs/{rid}/metrics/summary").json() == {}


def test_event_and_artifact_text_fits_its_column(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    kind = "k" * (max_length("events.kind") + 1)  # 51: VARCHAR(50) on PostgreSQL
    assert_names(client.post(f"/api/runs/{rid}/events", json={"kind": kind}), "body", "kind")
    r = client.post(f"/api/runs/{rid}/events", json={"kind": "x", "step": 2**63})
    assert_names(r, "body", "step")
    kind = "k" * (max_length("artifacts.kind") + 1)
    r = client.post(
        f"/api/runs/{rid}/artifacts", files={"file": ("a", b"x")}, data={"kind": kind, "path": "a"}
    )
    assert_names(r, "body", "kind")
    r = client.post(
        f"/api/runs/{rid}/artifacts", files={"file": ("a", b"x")}, data={"step": str(2**63)}
    )
    assert_names(r, "body", "step")


def test_job_numbers_beyond_the_columns_are_422(client: TestClient) -> None:
    for priority in (2**63, INT32_MAX + 1):  # jobs.priority is 32-bit on PostgreSQL
        body = {"config": {"steps": 100}, "priority": priority}
        assert_names(client.post("/api/jobs", json=body), "body", "priority")
    assert_names(client.post("/api/jobs", json={"config": {"seed": 1e20}}), "body", "config")
    assert_names(client.post("/api/jobs", json={"priority": True}), "body", "priority")
    assert_names(client.post("/api/sweeps", json={"priority": False}), "body", "priority")
    assert_names(client.post("/api/jobs", json={"tags": ["t"] * 10_000}), "body", "tags")
    assert client.get("/api/jobs").json()["count"] == 0


def test_artifact_paths_the_file_system_cannot_hold(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]

    def upload(path: str):
        return client.post(
            f"/api/runs/{rid}/artifacts", files={"file": ("f", b"x")}, data={"path": path}
        )

    assert upload("a" * 256).status_code == 400  # one component over NAME_MAX
    assert upload("é" * 128).status_code == 400  # 128 characters, 256 bytes
    assert upload("a" * 255).status_code == 201
    assert upload("file").status_code == 201
    r = upload("file/inner")
    assert r.status_code == 409 and "'file'" in r.json()["detail"], r.text
    assert upload("dir/inner").status_code == 201
    r = upload("dir")
    assert r.status_code == 409 and "directory" in r.json()["detail"], r.text
    names = {a["path"] for a in client.get(f"/api/runs/{rid}/artifacts").json()["data"]}
    assert names == {"a" * 255, "file", "dir/inner"}


def test_static_paths_no_file_can_have(client: TestClient, settings: Settings) -> None:
    settings.frontend_dist.mkdir(parents=True)
    (settings.frontend_dist / "index.html").write_text("<!doctype html><title>app</title>")
    for path in ("/x%00y", "/" + "a" * 5000, "/" + "/".join(["b" * 250] * 30)):
        r = client.get(path)
        assert r.status_code == 200 and "<title>app</title>" in r.text, (path[:40], r.text)


def test_a_refused_value_is_not_echoed_back_when_it_cannot_be(client: TestClient) -> None:
    # NaN in a job config: the 422 that names it must itself be valid JSON
    r = client.post(
        "/api/jobs",
        content='{"config": {"gamma": NaN}}',
        headers={"Content-Type": "application/json"},
    )
    assert_names(r, "body", "config")
    assert "finite" in r.json()["detail"][0]["msg"]
