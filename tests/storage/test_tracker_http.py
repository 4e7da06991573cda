"""The tracking client over HTTP against a real `anycost serve`: values arrive as logged, and
batches that could not be sent before close() are kept in the spill file and sent by the next
tracker of the same run. (The plain round trip is in tests/storage/test_tracker_http_api.py.)"""

from __future__ import annotations

import math
import os
import signal
from pathlib import Path

import pytest

from storage import Store
from storage.tracker import Tracker

# slow: a real `anycost serve` per test
pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]


def test_non_finite_values_survive_http(start_server, tmp_path: Path) -> None:
    """JSON has no NaN or infinity (orjson writes all three as null); the API takes the strings
    "nan", "inf", "-inf", so a diverged critic's +inf must not come back as NaN."""
    server = start_server()
    with Tracker.from_uri(server.url, data_dir=tmp_path / "client") as tr:
        run = tr.start_run()
        tr.log_metrics({"critic/q": math.inf, "critic/q_min": -math.inf, "loss": math.nan}, step=1)
    store = Store(server.database_url, server.data_dir)
    try:
        out = store.read_series([run])[run]
        assert {k: v["value"] for k, v in out.items()} == {
            "critic/q": ["inf"],
            "critic/q_min": ["-inf"],
            "loss": ["nan"],
        }
    finally:
        store.close()


def test_unsent_batches_are_spilled_and_replayed_by_the_next_tracker(
    start_server, tmp_path: Path
) -> None:
    server = start_server()
    spill = tmp_path / "client"
    tr = Tracker.from_uri(server.url, data_dir=spill, batch_points=100, close_timeout_s=1.0)
    run = tr.start_run(name="spilled")
    os.kill(server.process.pid, signal.SIGKILL)  # the server goes away for good
    server.process.wait()
    for step in range(1000):
        tr.log_metrics({"k": float(step)}, step=step)
    tr.close()  # cannot reach the server within close_timeout_s: keeps the batches on disk
    assert list((spill / "spill").glob(f"run-{run}-*.jsonl"))

    server = start_server(port=server.port, data_dir=server.data_dir)
    with Tracker.from_uri(server.url, data_dir=spill) as resumed:
        resumed.start_run(run_id=run)  # replays this run's spill file
        resumed.log_metrics({"k": 1000.0}, step=1000)

    store = Store(server.database_url, server.data_dir)
    try:
        s = store.read_series([run], max_points=None)[run]["k"]
        assert s["step"] == list(range(1001))
    finally:
        store.close()
    assert not list((spill / "spill").glob("*"))
