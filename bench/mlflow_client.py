"""Logs the ingest benchmark's workload into an MLflow tracking server with MlflowClient.log_batch.

Runs inside bench/.peers/mlflow-venv (not anycost's environment). Usage:
    python mlflow_client.py URL BATCHES MAX_POINTS MAX_SECONDS KEYS
For each batch size in BATCHES (comma-separated), into a fresh run: sends batches of that many
points (KEYS keys x size/KEYS steps) until MAX_POINTS are sent or MAX_SECONDS have passed (at least
one batch). Prints one JSON line: {size: {points, seconds, stored_k0, expected_k0}}.
MLflow's client splits a log_batch call into requests of at most 1,000 metrics (the server's limit).
"""

from __future__ import annotations

import json
import random
import sys
import time

from mlflow import MlflowClient
from mlflow.entities import Metric


def ingest(client: MlflowClient, exp: str, batch: int, max_points: int, max_s: float, n_keys: int):
    run_id = client.create_run(exp).info.run_id
    steps_per_batch = batch // n_keys
    rng = random.Random(0)
    sent, step0 = 0, 0
    t0 = time.perf_counter()
    while sent < max_points and (sent == 0 or time.perf_counter() - t0 < max_s):
        now_ms = int(time.time() * 1000)
        metrics = [
            Metric(f"bench/k{k}", rng.random(), now_ms, step)
            for k in range(n_keys)
            for step in range(step0, step0 + steps_per_batch)
        ]
        client.log_batch(run_id, metrics=metrics)
        sent += len(metrics)
        step0 += steps_per_batch
    seconds = time.perf_counter() - t0
    stored = len(client.get_metric_history(run_id, "bench/k0"))
    return {"points": sent, "seconds": seconds, "stored_k0": stored, "expected_k0": step0}


def main() -> None:
    url, batches, max_points, max_s, n_keys = sys.argv[1:6]
    client = MlflowClient(tracking_uri=url)
    exp = client.create_experiment(f"bench-{time.time_ns()}")
    # one untimed request first, into another run: the server's first write pays for lazy imports
    warm = client.create_run(exp).info.run_id
    now_ms = int(time.time() * 1000)
    client.log_batch(warm, metrics=[Metric("warm", 0.0, now_ms, i) for i in range(1000)])
    out = {
        size: ingest(client, exp, int(size), int(max_points), float(max_s), int(n_keys))
        for size in batches.split(",")
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
