"""The backend is killed (SIGKILL) while a client logs 100,000 points over HTTP, then started
again on the same port and database; once the client has closed, every point is stored once.

This is the tracking client's promise (buffer, retry with the same batch id, spill to a file while
the server is away, replay, flush on close) checked end to end against a real `anycost serve`.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from support.paths import REPO
from support.patience import patient

from storage import Store

pytestmark = [
    pytest.mark.slow,
    pytest.mark.timeout(240),
]  # slow: a real `anycost serve`, killed and started again

STEPS = 50_000
KEYS = ("train/loss", "eval/reward")  # 2 keys x 50,000 steps = 100,000 points

# The client paces itself (a few seconds of logging) so that the kill lands mid-stream, and uses
# small batches so that many are in flight, queued and spilled around the kill.
CLIENT = """
import sys, time
from storage.tracker import Tracker
url, spill, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
tr = Tracker.from_uri(url, data_dir=spill, batch_points=1000, flush_interval_s=0.2)
run = tr.start_run(name="kill-test")
print("run", run, flush=True)
for step in range(steps):
    tr.log_metrics({"train/loss": 1.0 / (step + 1), "eval/reward": step * 1e-4}, step=step)
    if step % 100 == 99:
        time.sleep(0.01)
    if step % 5000 == 4999:
        print("logged", step + 1, flush=True)
tr.close()
print("closed", tr.pending_points(), flush=True)
"""


def _stored(database_url: str, data_dir: Path, run: int) -> dict[str, np.ndarray]:
    store = Store(database_url, data_dir)
    try:
        return {k: s.steps for k, s in store.read_full(run).items()}
    finally:
        store.close()


def test_sigkill_during_logging_loses_and_doubles_nothing(start_server, tmp_path: Path) -> None:
    server = start_server()
    db, data_dir = server.database_url, server.data_dir
    client = subprocess.Popen(
        [sys.executable, "-c", CLIENT, server.url, str(tmp_path / "client"), str(STEPS)],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        run = int(client.stdout.readline().split()[1])
        # Wait until a good part is logged, then kill the server without any chance to clean up.
        while True:
            line = client.stdout.readline()
            assert line, f"client ended early: {client.stderr.read()}"
            if line.startswith("logged") and int(line.split()[1]) >= 15_000:
                break
        os.kill(server.process.pid, signal.SIGKILL)
        server.process.wait()

        stored_at_kill = sum(len(s) for s in _stored(db, data_dir, run).values())
        print(f"points stored when the server was killed: {stored_at_kill}")
        # the kill must land mid-stream for this test to mean anything
        assert 0 < stored_at_kill < len(KEYS) * STEPS

        time.sleep(2.0)  # the client keeps logging into its buffer and spill file meanwhile
        start_server(port=server.port, data_dir=data_dir)  # same port, same database

        rest, err = client.communicate(timeout=patient(180))
        assert client.returncode == 0, err
        assert rest.strip().splitlines()[-1] == "closed 0"
    finally:
        if client.poll() is None:
            client.kill()
            client.wait()

    stored = _stored(db, data_dir, run)
    assert set(stored) == set(KEYS)
    for key in KEYS:
        steps = stored[key]
        assert len(steps) == STEPS, f"{key}: {len(steps)} points stored, {STEPS} logged"
        assert np.array_equal(np.sort(steps), np.arange(STEPS)), key
    # the summary the dashboard shows agrees with the series
    store = Store(db, data_dir)
    try:
        summary = store.metric_summary(run)
        assert {k: v["count"] for k, v in summary.items()} == {k: STEPS for k in KEYS}
        assert summary["eval/reward"]["step"] == STEPS - 1
    finally:
        store.close()
    assert not list((tmp_path / "client" / "spill").glob("*")), "spilled batches left unsent"
