"""Dashboard speed in headless Chromium against a real `anycost serve` (SQLite in a tmp dir).

Workload: 50 runs × 4 metrics × 10,000 points each (2M points), written through the REST API.

  render_ms            time from navigation to every chart of Compare drawn with its data, for
                       the 50 runs and the 4 metrics: what a user opens after "select all →
                       Compare" (10 seeds of 5 methods, so Compare shows a seed band per method).
                       Median of REPEATS page loads. render_cold_ms: the same right after a
                       server restart (its series cache empty), coming from the Runs table.
                       render_first_launch_ms: the very first page a just-launched Chromium
                       loads, on a just-started server (Chromium's own start-up included).
                       render_run_ms is the same as render_ms for one run's page.
  live_latency_p95_ms  p95 over LIVE_POINTS points of the delay from the POST that stores a point
                       of an open run page's metric to the chart drawing that step.

Peer (same machine, same Chromium, same run): MLflow's UI on the first --peer-runs of these runs
(the same series, logged by MLflow's own client with log_batch into its SQLite store; 10 runs by
default, a seed comparison's size, because MLflow's ingest of 40k points a run takes seconds):

  mlflow_chart_ms      navigation to the experiment's chart view → a chart for each of the 4
                       metrics drawn with a line for every run. Median of REPEATS page loads.
  peer_compare_ms      anycost's Compare on the same runs and metrics (the ratio's denominator).
  chart_ratio_mlflow_over_anycost  mlflow_chart_ms / peer_compare_ms.

The page is instrumented through the chart code's `window.__anycostDrawn(title, lastX, n)` hook
(frontend/src/charts/timeseries.ts), called after every uPlot draw. Clocks: performance.now()
for render (navigation start is 0), Date.now() vs time.time() for live (one machine, one clock).

With --runs N it also measures the Runs page at scale (bench/runs_page.py: N runs × 20 keys, first
screen and filter, MLflow's table beside it with min(1000, N) runs) and adds its figures as
"runs_page".

Run: `uv run python bench/dashboard.py [--peer-runs 10] [--no-peer] [--runs 10000]` (needs
`npm run build` in frontend/ and /usr/bin/chromium; the peer's venv is made on the first run,
bench/mlflow_peer.py).
Last line: JSON with render_ms and live_latency_p95_ms (targets: both < 1000) and the peer's.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np
import orjson
import runs_page
from dashboard_peer import measure_mlflow_charts  # bench/ is on sys.path when run as a script
from harness import ServerProcess

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--no-first-run", "--disable-sync",
]  # fmt: skip
RUNS = 50
METHODS = ["constrained", "constrained-global", "fixed-penalty", "clipped-penalty", "unconstrained"]
KEYS = ["eval/reward", "eval/penalty", "critic/loss", "lagrange/lambda_mean"]
POINTS = 10_000
STRIDE = 10  # env steps between two points
REPEATS = 3
LIVE_POINTS = 40

# Records every draw: [title, lastX, points, performance.now(), Date.now()].
HOOK = """
window.__draws = [];
window.__anycostDrawn = (title, lastX, n) =>
  window.__draws.push([title, lastX, n, performance.now(), Date.now()]);
"""


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def workload() -> list[dict]:
    """RUNS runs (METHODS × seeds), each with KEYS × POINTS points; the last one stays running.
    Deterministic: the peer is given the same series."""
    rng = np.random.default_rng(0)
    steps = (np.arange(POINTS) * STRIDE).tolist()
    now = time.time()
    wall = (now - 3600 + np.arange(POINTS) * 0.36).tolist()
    runs = []
    for i in range(RUNS):
        method, s = METHODS[i % len(METHODS)], i // len(METHODS)
        t = np.linspace(0, 1, POINTS)
        series = {}
        for k, key in enumerate(KEYS):
            y = (1 - np.exp(-4 * t)) * (0.5 + 0.1 * k) + rng.normal(0, 0.05, POINTS)
            series[key] = {"step": steps, "value": y.tolist(), "wall_time": wall}
        runs.append({"name": f"bench-{method}-s{s}", "method": method, "seed": s,
                     "status": "running" if i == RUNS - 1 else "succeeded", "series": series})  # fmt: skip
    return runs


def seed(api: httpx.Client, runs: list[dict]) -> list[int]:
    """The workload's runs written through the REST API; their ids."""
    ids = []
    for r in runs:
        cfg = {"task": "cartpole-swingup", "method": r["method"], "seed": r["seed"],
               "steps": POINTS * STRIDE}  # fmt: skip
        body = {"name": r["name"], "task": cfg["task"], "method": r["method"], "seed": r["seed"],
                "config": cfg, "status": r["status"]}  # fmt: skip
        run = api.post("/api/runs", json=body)
        run.raise_for_status()
        rid = run.json()["id"]
        res = api.post(
            f"/api/runs/{rid}/metrics",
            content=orjson.dumps(r["series"]),
            headers={"Content-Type": "application/json"},
        )
        res.raise_for_status()
        ids.append(rid)
    return ids


def render_time(page, url: str, charts: list[str]) -> float:
    """ms from navigation start until every chart in `charts` has drawn with points."""
    page.goto(url)
    want = json.dumps(charts)
    page.wait_for_function(
        f"() => {{ const want = {want}; const got = new Set(window.__draws"
        ".filter(d => d[2] > 0).map(d => d[0])); return want.every(t => got.has(t)); }",
        timeout=30_000,
    )
    api_ms = page.evaluate(
        "() => performance.getEntriesByType('resource').filter(e => e.name.includes('/api/'))"
        ".map(e => [new URL(e.name).pathname, Math.round(e.startTime), Math.round(e.duration),"
        " e.transferSize])"
    )
    log(f"  {url.split('?')[0].rsplit('/', 1)[-1]}: API requests [path, start, ms, bytes] {api_ms}")
    return page.evaluate(
        f"() => {{ const want = {want}; return Math.max(...want.map(t => "
        "window.__draws.find(d => d[0] === t && d[2] > 0)[3])); }"
    )


def live_latencies(page, api: httpx.Client, url: str, run_id: int, key: str) -> list[float]:
    page.goto(url)
    page.wait_for_function(
        f"() => window.__draws.some(d => d[0] === {json.dumps(key)} && d[2] > 0)", timeout=30_000
    )
    out = []
    for i in range(LIVE_POINTS):
        step = POINTS * STRIDE + (i + 1) * STRIDE
        t0 = time.time() * 1000
        res = api.post(
            f"/api/runs/{run_id}/metrics",
            json={key: {"step": [step], "value": [0.9], "wall_time": [time.time()]}},
        )
        res.raise_for_status()
        seen = f"window.__draws.find(d => d[0] === {json.dumps(key)} && d[1] >= {step})"
        page.wait_for_function(f"() => !!{seen}", timeout=10_000)
        out.append(page.evaluate(f"() => {seen}[4]") - t0)
        time.sleep(0.2)  # a trainer flushes about once a second; do not flood the stream
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--peer-runs", type=int, default=10, help="runs the MLflow peer is given")
    ap.add_argument("--no-peer", action="store_true", help="measure anycost only")
    ap.add_argument("--runs", type=int, metavar="N",
                    help="also the Runs page with N runs × 20 keys beside MLflow's (bench/runs_page.py)")  # fmt: skip
    a = ap.parse_args()
    if a.runs is not None and a.runs < 200:
        print("bench/dashboard.py: --runs must be >= 200 (two pages)", file=sys.stderr)
        return 2
    if not 1 <= a.peer_runs <= RUNS:
        print(f"bench/dashboard.py: --peer-runs must be in 1 … {RUNS}", file=sys.stderr)
        return 2
    from playwright.sync_api import sync_playwright

    if not (REPO / "frontend" / "dist" / "index.html").is_file():
        print("bench/dashboard.py: build the dashboard first (cd frontend && npm run build)", file=sys.stderr)  # fmt: skip
        return 2
    with tempfile.TemporaryDirectory(prefix="anycost-bench-dash-") as tmp:
        data, log_path = Path(tmp) / "data", Path(tmp) / "anycost-server.log"
        data.mkdir()
        server = ServerProcess.start(data, log=log_path)
        url = server.url
        try:
            with httpx.Client(base_url=url, timeout=120) as api:
                t = time.monotonic()
                runs = workload()
                ids = seed(api, runs)
                log(
                    f"seeded {RUNS} runs × {len(KEYS)} × {POINTS} points in {time.monotonic() - t:.1f}s"
                )
                compare = f"{url}/compare?ids={','.join(map(str, ids))}&keys={','.join(KEYS)}"
                run_page = f"{url}/runs/{ids[-1]}"
                with sync_playwright() as p:
                    browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
                    ctx.add_init_script(HOOK)
                    page = ctx.new_page()
                    # The very first page of a just-launched Chromium, on a just-started server.
                    first_launch = render_time(page, compare, KEYS)
                    renders = [render_time(page, compare, KEYS) for _ in range(REPEATS)]
                    log(f"compare render ms: first launch {first_launch:.0f}, then {[round(r) for r in renders]}")  # fmt: skip
                    run_renders = [render_time(page, run_page, KEYS) for _ in range(REPEATS)]
                    log(f"run page render ms: {[round(r) for r in run_renders]}")
                    if not a.no_peer:  # ours on the runs the peer is given
                        few = ",".join(map(str, ids[: a.peer_runs]))
                        compare_few = f"{url}/compare?ids={few}&keys={','.join(KEYS)}"
                        peer_compare = [
                            render_time(page, compare_few, KEYS) for _ in range(REPEATS)
                        ]
                    lat = live_latencies(page, api, run_page, ids[-1], KEYS[0])
                    # Cold series cache: the server restarts (same data and port) and the user
                    # comes from the Runs table to Compare, as after "select all → Compare".
                    page.goto("about:blank")
                    server.stop(grace=30)
                    server = ServerProcess.start(data, port=server.port, log=log_path)
                    page.goto(f"{url}/runs")
                    page.wait_for_function(
                        "() => document.querySelectorAll('.runs-table tbody tr[data-run-id]')"
                        f".length === {RUNS}",
                        timeout=30_000,
                    )
                    cold = render_time(page, compare, KEYS)
                    log(f"compare render ms after a server restart (cold series cache): {cold:.0f}")
                    peer = {}
                    if not a.no_peer:
                        work = Path(tmp) / "mlflow"
                        peer = measure_mlflow_charts(browser, work, runs[: a.peer_runs], KEYS,
                                                     REPEATS, log)  # fmt: skip
                    browser.close()
        finally:
            server.stop(grace=30)
    lat.sort()
    p95 = lat[min(len(lat) - 1, int(round(0.95 * (len(lat) - 1))))]
    log(f"live latency ms: median {statistics.median(lat):.0f}, p95 {p95:.0f}, max {lat[-1]:.0f}")
    result = {
        "view": f"compare: {RUNS} runs x {len(KEYS)} charts (seed bands by method)",
        "points_stored": RUNS * len(KEYS) * POINTS,
        "render_ms": round(statistics.median(renders), 1),
        "render_cold_ms": round(cold, 1),
        "render_first_launch_ms": round(first_launch, 1),
        "render_run_ms": round(statistics.median(run_renders), 1),
        "live_latency_p50_ms": round(statistics.median(lat), 1),
        "live_latency_p95_ms": round(p95, 1),
        "live_samples": len(lat),
    }
    if peer:
        result["peer_runs"] = a.peer_runs
        result["peer_compare_ms"] = round(statistics.median(peer_compare), 1)
        result.update(peer)
        result["chart_ratio_mlflow_over_anycost"] = round(
            peer["mlflow_chart_ms"] / result["peer_compare_ms"], 2
        )
    if a.runs is not None:
        result["runs_page"] = runs_page.measure(a.runs, min(1_000, a.runs), a.no_peer)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
