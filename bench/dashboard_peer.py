"""bench/dashboard.py's peer: MLflow's chart view on the same runs, in the same Chromium.

The runs (name, method, seed and every point of each series) go to MLflow's own client in its
venv (bench/mlflow_peer.py) as a JSON file; it logs them with log_batch (1,000 metrics per call,
MLflow's limit) into a SQLite store, then `mlflow server` serves that store and Chromium opens the
experiment's chart view, which draws one chart per metric with a line per visible run (in a page
tall enough to hold them all: MLflow draws a chart once it is scrolled into view).
"""

from __future__ import annotations

import json
import statistics
from pathlib import Path

import mlflow_peer  # bench/ is on sys.path when this file runs as a script
from harness import free_port

FILL = r"""
import json, sys, time
from mlflow import MlflowClient
from mlflow.entities import Metric, Param
uri, path = sys.argv[1], sys.argv[2]
runs = json.load(open(path))
client = MlflowClient(tracking_uri=uri)
exp = client.create_experiment("bench-compare")
t0 = time.monotonic()
for r in runs:
    run = client.create_run(exp, run_name=r["name"])
    metrics = [Metric(key, v, int(w * 1000), s) for key, ser in r["series"].items()
               for s, v, w in zip(ser["step"], ser["value"], ser["wall_time"])]
    params = [Param("method", r["method"]), Param("seed", str(r["seed"]))]
    for i in range(0, len(metrics), 1000):
        client.log_batch(run.info.run_id, metrics=metrics[i:i + 1000],
                         params=params if i == 0 else [])
    client.set_terminated(run.info.run_id)
print(exp, time.monotonic() - t0)
"""

# Every metric's chart drawn with a line per run: plotly's traces in each chart of the view.
DRAWN = """([keys, runs]) => {
  const plots = [...document.querySelectorAll('.js-plotly-plot')];
  const full = plots.filter(p => p.querySelectorAll('.scatterlayer .trace').length >= runs);
  return full.length >= keys;
}"""


def measure_mlflow_charts(browser, work: Path, runs: list[dict], keys: list[str], repeats: int,
                          log) -> dict:  # fmt: skip
    """Fill MLflow with ``runs`` and time its chart view; the figures for the bench's JSON."""
    mlflow_peer.ensure_installed(log)
    work.mkdir(parents=True, exist_ok=True)
    db, payload = work / "mlflow.db", work / "runs.json"
    payload.write_text(json.dumps(runs))
    points = sum(len(s["step"]) for r in runs for s in r["series"].values())
    log(
        f"filling MLflow's store with {len(runs)} runs, {points} points (its client, log_batch) ..."
    )
    exp_id, fill_s = mlflow_peer.fill(FILL, db, str(payload), log=log)
    server = mlflow_peer.start_on(db, work, free_port(), log)
    url = f"{server.url}/#/experiments/{exp_id}/runs?compareRunsMode=CHART"
    times = []
    # One browser context for every load, as anycost's Compare is timed (its scripts cached
    # after the first load, which is reported apart).
    # MLflow draws a chart only once it scrolls into view: a page tall enough for all of them
    # stands for the user scrolling to each (anycost's Compare draws them all).
    context = browser.new_context(viewport={"width": 1280, "height": 2400})
    page = context.new_page()
    try:
        for _ in range(repeats + 1):
            page.goto("about:blank")
            page.goto(url)
            page.wait_for_function(DRAWN, arg=[len(keys), len(runs)], timeout=180_000)
            times.append(page.evaluate("performance.now()"))
    finally:
        context.close()
        server.stop()
    log(f"mlflow chart view ms: {[round(t) for t in times]}")
    return {"mlflow_version": mlflow_peer.version(), "mlflow_points": points,
            "mlflow_fill_s": round(fill_s, 1),
            "mlflow_chart_first_ms": round(times[0], 1),
            "mlflow_chart_ms": round(statistics.median(times[1:]), 1)}  # fmt: skip
