"""Ingest benchmark: how fast points get into anycost, how fast a long series comes out, and
the same ingest workload against MLflow's tracking server.

Measures on this machine, in one run:
  - points/s into `anycost serve` (a real uvicorn subprocess, SQLite) over HTTP with batches of
    1,000 and 10,000 points, one client sending batches back to back as the tracker does;
  - points/s through the tracking client itself (Tracker.from_uri("http://…"), end to end);
  - points/s through the direct store (Store.write_batch into a SQLite file);
  - the time of `GET /api/runs/{id}/metrics` for a 1,000,000-point series downsampled to 1,000
    points: the first request (cold) and the median of several (warm);
  - MLflow's tracking server (SQLite backend, installed into bench/.peers/mlflow-venv by this
    script) with MlflowClient.log_batch at the same batch sizes, on a smaller, time-boxed volume.

    uv run python bench/ingest.py [--quick]

The last line printed is one JSON object with every figure. Headline keys: http_points_per_s and
direct_points_per_s are at batches of 10,000 (the tracker's batch size); read_1m_to_1k_ms is the
warm median; mlflow_points_per_s is MLflow's best batch size (its server takes at most 1,000
metrics per request; its client splits larger calls); ratio_vs_mlflow = the two headline rates,
ratio_vs_mlflow_1k / _10k compare equal batch sizes. MLflow's GenAI job runner is switched off
(MLFLOW_SERVER_ENABLE_JOB_EXECUTION=false): its 9 extra processes would only slow MLflow down.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import sys
import tempfile
import time
import uuid
from pathlib import Path

import httpx
import mlflow_peer  # bench/ is on sys.path when this file runs as a script
import numpy as np
import orjson
from harness import ServerProcess, free_port

from storage import MAX_BATCH_POINTS, Store
from storage.migrate import upgrade
from storage.tracker import Tracker

JSON = {"Content-Type": "application/json"}

KEYS = 10  # a batch is KEYS keys x batch/KEYS steps, like a trainer logging 10 metrics per step
READ_POINTS = 1_000_000
READ_TO = 1000

# Points per batch size. MLflow is time-boxed (seconds per batch size, at least one batch: in
# --quick the 10,000 size is exactly one log_batch call, which MLflow's client sends as 10 requests).
VOLUMES = {
    "full": {
        "http": 1_000_000,
        "direct": 1_000_000,
        "tracker": 500_000,
        "reads": 20,
        "mlflow": 20_000,
        "mlflow_s": 30.0,
        "mlflow_batches": (1000, 10_000),
    },
    "quick": {
        "http": 200_000,
        "direct": 200_000,
        "tracker": 100_000,
        "reads": 7,
        "mlflow": 10_000,
        "mlflow_s": 2.0,
        "mlflow_batches": (1000, 10_000),
    },
}


def log(msg: str) -> None:
    print(msg, flush=True)


def columns(step0: int, batch: int, rng: random.Random, now: float) -> dict:
    """One batch: KEYS keys, batch/KEYS consecutive steps each, random values."""
    steps = list(range(step0, step0 + batch // KEYS))
    walls = [now] * len(steps)
    return {
        f"bench/k{k}": {"step": steps, "value": [rng.random() for _ in steps], "wall_time": walls}
        for k in range(KEYS)
    }


def rate(points: int, seconds: float) -> float:
    return points / seconds if seconds > 0 else float("nan")


def bench_http(url: str, batch: int, total: int) -> float:
    """Batches POSTed back to back on one keep-alive connection; points/s (body encoding included)."""
    with httpx.Client(base_url=url, timeout=120) as c:
        run = c.post("/api/runs", json={"experiment": "bench", "name": f"http-{batch}"}).json()[
            "id"
        ]
        rng, n_batches = random.Random(0), total // batch
        bodies = [columns(i * batch // KEYS, batch, rng, time.time()) for i in range(n_batches)]
        warm = c.post("/api/runs", json={"experiment": "bench", "name": "warm-up"}).json()["id"]
        c.post(
            f"/api/runs/{warm}/metrics", content=orjson.dumps(bodies[0]), headers=JSON
        )  # untimed
        t0 = time.perf_counter()
        for body in bodies:
            r = c.post(
                f"/api/runs/{run}/metrics",
                content=orjson.dumps(body),
                headers={"Content-Type": "application/json", "Idempotency-Key": uuid.uuid4().hex},
            )
            if r.status_code != 200 or r.json()["written"] != batch:
                raise RuntimeError(f"POST metrics answered {r.status_code}: {r.text[:300]}")
        seconds = time.perf_counter() - t0
        count = c.get(f"/api/runs/{run}/metrics/summary").json()
        stored = sum(v["count"] for v in count.values()) if isinstance(count, dict) else None
        if stored is not None and stored != n_batches * batch:
            raise RuntimeError(f"server holds {stored} points, {n_batches * batch} were sent")
    return rate(n_batches * batch, seconds)


def bench_tracker(url: str, total: int, spill: Path) -> float:
    """The tracking client end to end: log_metrics of KEYS values per step until flush() says
    everything is stored (close() is left out: it can idle up to one flush interval, see report)."""
    tr = Tracker.from_uri(url, data_dir=spill)
    tr.start_run(experiment="bench", name="tracker")
    values = {f"bench/k{k}": 0.5 for k in range(KEYS)}
    t0 = time.perf_counter()
    for step in range(total // KEYS):
        tr.log_metrics(values, step=step)
    if not tr.flush():
        raise RuntimeError("tracker could not flush")
    seconds = time.perf_counter() - t0
    tr.close()
    return rate(total, seconds)


def bench_direct(store: Store, batch: int, total: int) -> float:
    run = store.create_run(experiment="bench", name=f"direct-{batch}").id
    rng, n_batches = random.Random(0), total // batch
    bodies = [columns(i * batch // KEYS, batch, rng, time.time()) for i in range(n_batches)]
    t0 = time.perf_counter()
    for body in bodies:
        store.write_batch(run, body, batch_id=uuid.uuid4().hex)
    return rate(n_batches * batch, time.perf_counter() - t0)


def write_long_series(store: Store, n: int) -> int:
    """A 1,000,000-point noisy series with spikes, written in max-size batches."""
    run = store.create_run(experiment="bench", name="read-1m").id
    rng = np.random.default_rng(0)
    values = np.cumsum(rng.normal(0, 1, n))
    values[rng.integers(0, n, 20)] += 1e4
    for a in range(0, n, MAX_BATCH_POINTS):
        steps = list(range(a, min(n, a + MAX_BATCH_POINTS)))
        store.write_batch(
            run, {"train/loss": {"step": steps, "value": values[a : a + len(steps)].tolist()}}
        )
    return run


def bench_read(url: str, run: int, repeats: int) -> tuple[float, float, int]:
    """(cold ms, warm median ms, points returned) of the downsampled GET of the long series."""
    path = f"/api/runs/{run}/metrics?keys=train/loss&max_points={READ_TO}"
    times = []
    with httpx.Client(base_url=url, timeout=60) as c:
        c.get("/api/health")  # connect first: the timing is of the request, not the TCP handshake
        for _ in range(repeats + 1):
            t0 = time.perf_counter()
            r = c.get(path)
            times.append((time.perf_counter() - t0) * 1000)
            r.raise_for_status()
    s = r.json()["series"]["train/loss"]
    if s["count"] != READ_POINTS or len(s["step"]) > READ_TO:
        raise RuntimeError(f"read returned count={s['count']} with {len(s['step'])} points")
    return times[0], statistics.median(times[1:]), len(s["step"])


def bench_mlflow(vol: dict, work: Path, out: dict) -> None:
    out["mlflow_install_s"] = round(mlflow_peer.ensure_installed(log), 1)
    out["mlflow_version"] = mlflow_peer.version()
    server = mlflow_peer.start(work / "mlflow", free_port(), log)
    out["mlflow_startup_s"] = round(server.startup_s, 1)
    try:
        results = mlflow_peer.ingest(
            server.url, vol["mlflow_batches"], vol["mlflow"], vol["mlflow_s"], KEYS
        )
        for batch, res in results.items():
            if res["stored_k0"] != res["expected_k0"]:
                raise RuntimeError(
                    f"mlflow stored {res['stored_k0']} of {res['expected_k0']} points"
                )
            name = f"mlflow_{batch // 1000}k_points_per_s"
            out[name] = round(rate(res["points"], res["seconds"]))
            log(
                f"mlflow  log_batch {batch:>6}: {res['points']:>9} points in {res['seconds']:6.2f} s"
                f" = {out[name]:>9,} points/s"
            )
    finally:
        server.stop()


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="smaller volumes; finishes within ~50 s")
    p.add_argument("--no-mlflow", action="store_true", help="skip the MLflow comparison")
    args = p.parse_args()
    vol = VOLUMES["quick" if args.quick else "full"]
    out: dict = {"mode": "quick" if args.quick else "full", "cpus": os.cpu_count()}
    t_start = time.monotonic()

    with tempfile.TemporaryDirectory(prefix="anycost-bench-") as tmp:
        work = Path(tmp)
        data = work / "server-data"
        data.mkdir()
        server = ServerProcess.start(data, log=work / "anycost-server.log")
        url = server.url
        try:
            for batch in (1000, 10_000):
                r = bench_http(url, batch, vol["http"])
                out[f"http_{batch // 1000}k_points_per_s"] = round(r)
                log(
                    f"anycost HTTP batch  {batch:>6}: {vol['http']:>9} points = {r:>12,.0f} points/s"
                )
            r = bench_tracker(url, vol["tracker"], work / "spill")
            out["tracker_http_points_per_s"] = round(r)
            log(f"anycost Tracker over HTTP: {vol['tracker']:>9} points = {r:>12,.0f} points/s")

            direct_url = f"sqlite:///{work / 'direct.db'}"
            upgrade(direct_url)
            direct = Store(direct_url, work / "direct-data")
            try:
                for batch in (1000, 10_000):
                    r = bench_direct(direct, batch, vol["direct"])
                    out[f"direct_{batch // 1000}k_points_per_s"] = round(r)
                    log(f"anycost Store.write_batch {batch:>6}: {r:>12,.0f} points/s")
            finally:
                direct.close()

            # the long series goes into the server's own database, written around the server
            long_store = Store(f"sqlite:///{data / 'anycost.db'}", data)
            try:
                t0 = time.perf_counter()
                run = write_long_series(long_store, READ_POINTS)
                log(f"wrote a {READ_POINTS:,}-point series in {time.perf_counter() - t0:.1f} s")
                t0 = time.perf_counter()
                long_store.read_series([run], ["train/loss"], max_points=READ_TO)
                out["read_1m_to_1k_store_ms"] = round((time.perf_counter() - t0) * 1000, 1)
            finally:
                long_store.close()
            cold, warm, n = bench_read(url, run, vol["reads"])
            out["read_1m_to_1k_cold_ms"], out["read_1m_to_1k_ms"] = round(cold, 1), round(warm, 1)
            log(f"GET 1M -> {n} points: cold {cold:.1f} ms, warm median {warm:.1f} ms")
        finally:
            server.stop()
        t_anycost = time.monotonic() - t_start

        if not args.no_mlflow:
            bench_mlflow(vol, work, out)

    out["http_points_per_s"] = out["http_10k_points_per_s"]
    out["direct_points_per_s"] = out["direct_10k_points_per_s"]
    mlflow_rates = [
        v for k, v in out.items() if k.startswith("mlflow_") and k.endswith("k_points_per_s")
    ]
    if mlflow_rates:
        # the headline compares anycost at its usual batch size (10,000, the tracker's) with
        # MLflow at its best measured batch size (its server takes at most 1,000 per request)
        out["mlflow_points_per_s"] = max(mlflow_rates)
        out["ratio_vs_mlflow"] = round(out["http_points_per_s"] / out["mlflow_points_per_s"], 1)
        for size in ("1k", "10k"):
            if f"mlflow_{size}_points_per_s" in out:
                out[f"ratio_vs_mlflow_{size}"] = round(
                    out[f"http_{size}_points_per_s"] / out[f"mlflow_{size}_points_per_s"], 1
                )
        same = ", ".join(
            f"{out[k]}x at {k.rsplit('_', 1)[1]}" for k in out if k.startswith("ratio_vs_mlflow_")
        )
        log(
            f"anycost HTTP {out['http_points_per_s']:,} points/s vs MLflow "
            f"{out['mlflow_points_per_s']:,} points/s: {out['ratio_vs_mlflow']}x (same batch size: {same})"
        )
    out["targets_met"] = out["http_points_per_s"] >= 100_000 and out["read_1m_to_1k_ms"] <= 50
    out["anycost_s"] = round(t_anycost, 1)
    out["total_s"] = round(time.monotonic() - t_start - out.get("mlflow_install_s", 0), 1)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
