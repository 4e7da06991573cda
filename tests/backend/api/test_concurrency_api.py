"""8 processes write to one SQLite-backed `anycost serve` at once: no point is lost or doubled,
and no "database is locked" (nor any other error) reaches a client."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
from support.patience import patient

pytestmark = pytest.mark.slow  # a real `anycost serve` and 8 writer processes

WORKERS = 8
BATCHES = 20
POINTS = 1000

# Each worker creates its own run (concurrently, in a new experiment), then interleaves batches
# into its run and into one run shared by all, with no retries: any failure is reported.
WORKER = """
import json, os, sys, time, httpx
url, shared, index, go, batches, points, timeout = sys.argv[1:8]
shared, index, batches, points = int(shared), int(index), int(batches), int(points)
while not os.path.exists(go):
    time.sleep(0.005)
failures = []
with httpx.Client(base_url=url, timeout=float(timeout)) as c:
    r = c.post("/api/runs", json={"experiment": "concurrency", "name": f"worker-{index}"})
    if r.status_code != 201:
        failures.append([r.status_code, r.text])
        print(json.dumps({"run": None, "failures": failures})); sys.exit()
    own = r.json()["id"]
    for b in range(batches):
        steps = list(range(b * points, (b + 1) * points))
        mine = {f"worker/{index}": {"step": steps, "value": [float(s) for s in steps]}}
        offset = index * batches * points
        common = {"shared/k": {"step": [offset + s for s in steps], "value": [float(index)] * points}}
        for run_id, batch in ((own, mine), (shared, common)):
            r = c.post(f"/api/runs/{run_id}/metrics", json=batch)
            if r.status_code != 200 or r.json() != {"written": points}:
                failures.append([r.status_code, r.text[:300]])
print(json.dumps({"run": own, "failures": failures}))
"""


def test_eight_writers_lose_nothing(live_server: Any, tmp_path: Path) -> None:
    url = live_server.url
    shared = httpx.post(f"{url}/api/runs", json={"name": "shared"}).json()["id"]
    go = tmp_path / "go"
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-c",
                WORKER,
                url,
                str(shared),
                str(i),
                str(go),
                str(BATCHES),
                str(POINTS),
                str(patient(120)),  # the worker's request timeout, as patient as ours
            ],
            stdout=subprocess.PIPE,
            text=True,
        )
        for i in range(WORKERS)
    ]
    time.sleep(1.0)  # let every interpreter start, then release them together
    go.touch()
    results = []
    for p in procs:
        out, _ = p.communicate(timeout=patient(240))
        assert p.returncode == 0
        results.append(json.loads(out.strip().splitlines()[-1]))

    failures = [f for r in results for f in r["failures"]]
    assert failures == [], failures[:3]
    assert "database is locked" not in live_server.log.read_text()

    def stored(run_id: int, key: str) -> list[int]:
        r = httpx.get(
            f"{url}/api/runs/{run_id}/metrics",
            params={"keys": key, "max_points": 1_000_000},
            timeout=patient(60),
        )
        s = r.json()["series"][key]
        assert s["downsampled"] is False
        return s["step"]

    per_worker = BATCHES * POINTS
    for i, r in enumerate(results):
        assert stored(r["run"], f"worker/{i}") == list(range(per_worker))
    assert stored(shared, "shared/k") == list(range(WORKERS * per_worker))
    summary = httpx.get(f"{url}/api/runs/{shared}/metrics/summary").json()["shared/k"]
    assert summary["count"] == WORKERS * per_worker
    assert summary["step"] == WORKERS * per_worker - 1
