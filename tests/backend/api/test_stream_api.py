"""The live stream (SSE) against a real `anycost serve`: points, status changes and artifacts
appear as they are stored, whether they came through the API or straight into the store."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import httpx
import pytest

from storage import Store

pytestmark = pytest.mark.slow  # a real `anycost serve` for the module


@pytest.fixture
def server(module_server: Any) -> Any:
    return module_server


class Stream:
    """Reads SSE events (`event:` + `data:` lines) from an open response."""

    def __init__(self, response: httpx.Response):
        self.lines = response.iter_lines()

    def wait_subscribed(self) -> None:
        for line in self.lines:
            if line == "event: ready":
                return

    def next_event(self, kind: str) -> dict:
        event = None
        for line in self.lines:
            if line.startswith("event: "):
                event = line[len("event: ") :]
            elif line.startswith("data: ") and event == kind:
                return json.loads(line[len("data: ") :])
            elif line == "":
                event = None
        raise AssertionError(f"stream ended before a {kind!r} event")


@contextmanager
def open_stream(url: str) -> Iterator[Stream]:
    # The read timeout bounds every wait: a missing event fails the test instead of hanging it.
    with httpx.stream("GET", url, timeout=httpx.Timeout(10.0)) as r:
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("text/event-stream")
        s = Stream(r)
        s.wait_subscribed()
        yield s


def new_run(server: Any, **body) -> int:
    return httpx.post(f"{server.url}/api/runs", json=body).json()["id"]


def test_a_written_point_appears_on_the_run_stream(server: Any) -> None:
    rid = new_run(server)
    with open_stream(f"{server.url}/api/runs/{rid}/stream") as stream:
        batch = {"eval/reward": {"step": [100], "value": [0.93], "wall_time": [1.5]}}
        httpx.post(f"{server.url}/api/runs/{rid}/metrics", json=batch).raise_for_status()
        msg = stream.next_event("metrics")
    assert msg["run_id"] == rid
    assert msg["series"]["eval/reward"] == {"step": [100], "value": [0.93], "wall_time": [1.5]}


def test_a_status_change_appears_on_the_all_runs_stream(server: Any) -> None:
    rid = new_run(server)
    with open_stream(f"{server.url}/api/stream") as stream:
        httpx.patch(f"{server.url}/api/runs/{rid}", json={"status": "running"}).raise_for_status()
        msg = stream.next_event("status")
    assert msg == {"run_id": rid, "status": "running"}


def test_direct_store_writes_reach_the_stream(server: Any) -> None:
    # A trainer with a sqlite:/// tracking URI writes past the API; the poller still sees it.
    rid = new_run(server)
    store = Store(server.database_url, server.data_dir)
    try:
        with open_stream(f"{server.url}/api/runs/{rid}/stream") as stream:
            store.write_batch(rid, {"train/cost": {"step": [1, 2], "value": [3.0, "inf"]}})
            points = stream.next_event("metrics")
            store.save_artifact(rid, b"rollout", "rollouts/ep0.rrd", "rollout", step=2)
            artifact = stream.next_event("artifact")
    finally:
        store.close()
    assert points["series"]["train/cost"]["value"] == [3.0, "inf"]
    assert artifact["run_id"] == rid and artifact["artifact"]["path"] == "rollouts/ep0.rrd"


def test_run_stream_only_carries_its_run(server: Any) -> None:
    mine, other = new_run(server), new_run(server)
    with open_stream(f"{server.url}/api/runs/{mine}/stream") as stream:
        for rid, v in ((other, 1.0), (mine, 2.0)):
            batch = {"k": {"step": [1], "value": [v]}}
            httpx.post(f"{server.url}/api/runs/{rid}/metrics", json=batch).raise_for_status()
        msg = stream.next_event("metrics")
    assert msg["run_id"] == mine and msg["series"]["k"]["value"] == [2.0]


def test_unknown_run_stream_is_404(server: Any) -> None:
    assert httpx.get(f"{server.url}/api/runs/99999/stream").status_code == 404


def test_serve_prints_the_dashboard_url(server: Any) -> None:
    port = server.url.rsplit(":", 1)[1]
    assert server.first_line == f"anycost dashboard: http://127.0.0.1:{port}/"
