"""The Runs page with many runs (issue 17's scale target), and MLflow's UI on the same runs.

Workload: RUNS runs × KEYS metric keys (POINTS points each) with params (method, alpha, seed,
lr) and tags, written straight into a SQLite store (the server is started on it afterwards; how
fast runs are logged is bench/ingest.py's business). Measured in headless Chromium, median of
REPEATS page loads:

  first_screen_ms   navigation → the first page of the Runs table drawn (its 100 rows)
  filter_ms         a filter-language query typed and entered → the table showing its matches
                    (`params.alpha < 0.01 and metrics.eval/reward > 0.5`, counted in SQL)
  sort_ms           a click on a metric column's header → the page re-sorted by the server

Peer (same machine, same Chromium, same run): MLflow's tracking server and UI, its SQLite store
filled with the same kind of runs by MLflow's own client in bench/.peers/mlflow-venv (the volume
is --peer-runs, smaller by default: MLflow's client logs a run in tens of milliseconds):

  mlflow_first_screen_ms  navigation → the experiment's runs table showing rows
  mlflow_chart_ms         navigation to the experiment's chart view → its first metric chart drawn

    uv run python bench/runs_page.py [--runs 10000] [--peer-runs 1000] [--no-peer]

Last line: one JSON object with the figures above and the ratios (MLflow / anycost) of the first
screens and of the metric filter, which both can say (MLflow pages its table by 100 as well: its
search counts as done when its first row is the newest matching run). Targets
(issue 17): first screen ≤ 1000 ms and filter ≤ 300 ms at 10,000 runs.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import mlflow_peer  # bench/ is on sys.path when this file runs as a script
from harness import ServerProcess, free_port

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from storage import Store  # noqa: E402
from storage.migrate import upgrade  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-sync",
                 "--disable-background-networking", "--disable-component-update"]  # fmt: skip
KEYS = 20
POINTS = 10
REPEATS = 3
METHODS = ("constrained", "constrained-global", "fixed-penalty", "clipped-penalty", "unconstrained")
FILTER = "params.alpha < 0.01 and metrics.eval/reward > 0.5"
METRIC_FILTER = "metrics.eval/reward > 0.5"  # what MLflow's search box can say too
MLFLOW_FILTER = "metrics.`eval/reward` > 0.5"
HERE = Path(__file__).resolve().parent


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run_fields(i: int) -> tuple[dict, dict[str, float]]:
    """Run i's params and its final metric values (deterministic, so both tools hold the same)."""
    alpha = [1e-4, 1e-3, 1e-2, 1e-1][i % 4]
    params = {"method": METHODS[i % len(METHODS)], "alpha": alpha, "seed": i % 10,
              "lr": 3e-4 * (1 + i % 3), "task": "cartpole-swingup"}  # fmt: skip
    finals = {"eval/reward": (i * 37 % 100) / 100}
    finals |= {f"eval/k{k}": ((i * 7919 + k * 104729) % 1000) / 1000 for k in range(1, KEYS)}
    return params, finals


def fill_store(data: Path, runs: int) -> float:
    url = f"sqlite:///{data / 'anycost.db'}"
    upgrade(url)
    store = Store(url, data)
    t0 = time.monotonic()
    steps = [s * 1000 for s in range(1, POINTS + 1)]
    try:
        for i in range(runs):
            params, finals = run_fields(i)
            run = store.create_run(experiment="scale", name=f"run-{i:05d}", config=params,
                                   task=params["task"], method=params["method"],
                                   seed=params["seed"], status="succeeded",
                                   tags=["paper"] if i % 5 == 0 else [])  # fmt: skip
            batch = {k: {"step": steps, "value": [v * s / steps[-1] for s in steps]}
                     for k, v in finals.items()}  # fmt: skip
            store.write_batch(run.id, batch)
            if i and i % 2000 == 0:
                log(f"  {i} runs stored")
        return time.monotonic() - t0
    finally:
        store.close()


def expected_count(data: Path, text: str) -> int:
    store = Store(f"sqlite:///{data / 'anycost.db'}", data)
    try:
        return store.list_runs(filter=text, limit=1)[1]
    finally:
        store.close()


def median_ms(samples: list[float]) -> float:
    return round(statistics.median(samples), 1)


def _filter_ms(page, text: str, matches: int) -> float:
    want = f"of {matches} runs"
    page.fill("input[name=filter]", text)
    t0 = page.evaluate("performance.now()")
    page.press("input[name=filter]", "Enter")
    page.wait_for_function(
        f"document.querySelector('.footer-line > span.muted').textContent.endsWith({want!r})",
        timeout=60_000,
    )
    return page.evaluate("performance.now()") - t0


def measure_anycost(browser, url: str, total: int, matches: dict[str, int]) -> dict:
    first, filt, filt_metric, sort = [], [], [], []
    for _ in range(REPEATS):
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.goto(f"{url}/runs")
        page.wait_for_function(
            "document.querySelectorAll('.runs-table tbody tr[data-run-id]').length === 100",
            timeout=60_000,
        )
        first.append(page.evaluate("performance.now()"))
        assert (
            page.locator(".footer-line > span.muted")
            .first.inner_text()
            .endswith(f"of {total} runs")
        )
        filt_metric.append(_filter_ms(page, METRIC_FILTER, matches[METRIC_FILTER]))
        filt.append(_filter_ms(page, FILTER, matches[FILTER]))
        before = page.locator(".runs-table tbody tr[data-run-id]").first.get_attribute(
            "data-run-id"
        )
        t0 = page.evaluate("performance.now()")
        page.click('th[data-col="h:reward"]')
        page.wait_for_function(
            "document.querySelector('.runs-table tbody tr[data-run-id]').dataset.runId !== "
            f"{before!r}",
            timeout=60_000,
        )
        sort.append(page.evaluate("performance.now()") - t0)
        page.close()
    return {"first_screen_ms": median_ms(first), "filter_ms": median_ms(filt),
            "filter_metric_ms": median_ms(filt_metric), "sort_ms": median_ms(sort)}  # fmt: skip


PEER_FILL = r"""
import sys, time
from mlflow import MlflowClient
from mlflow.entities import Metric, Param, RunTag
uri, runs, keys, points = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
client = MlflowClient(tracking_uri=uri)
exp = client.create_experiment("scale")
methods = ("constrained", "constrained-global", "fixed-penalty", "clipped-penalty", "unconstrained")
t0 = time.monotonic()
for i in range(runs):
    r = client.create_run(exp, run_name=f"run-{i:05d}")
    alpha = [1e-4, 1e-3, 1e-2, 1e-1][i % 4]
    params = {"method": methods[i % 5], "alpha": alpha, "seed": i % 10, "lr": 3e-4 * (1 + i % 3),
              "task": "cartpole-swingup"}
    finals = {"eval/reward": (i * 37 % 100) / 100}
    finals |= {f"eval/k{k}": ((i * 7919 + k * 104729) % 1000) / 1000 for k in range(1, keys)}
    now = int(time.time() * 1000)
    metrics = [Metric(k, v * s / points, now, s * 1000) for k, v in finals.items()
               for s in range(1, points + 1)]
    client.log_batch(r.info.run_id, metrics=metrics,
                     params=[Param(k, str(v)) for k, v in params.items()],
                     tags=[RunTag("paper", "")] if i % 5 == 0 else [])
    client.set_terminated(r.info.run_id)
print(exp, time.monotonic() - t0)
"""


def measure_mlflow(browser, work: Path, runs: int, first_match: str) -> dict:
    mlflow_peer.ensure_installed(log)
    db = work / "mlflow.db"
    log(f"filling MLflow's store with {runs} runs (its own client, SQLite) ...")
    exp_id, fill_s = mlflow_peer.fill(PEER_FILL, db, str(runs), str(KEYS), str(POINTS), log=log)
    server = mlflow_peer.start_on(db, work, free_port(), log)
    first, filt, chart = [], [], []
    runs_url = f"{server.url}/#/experiments/{exp_id}/runs"
    try:
        for _ in range(REPEATS):
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(runs_url)
            page.wait_for_function(
                "document.querySelectorAll('.ag-row a[href*=\"/runs/\"]').length > 0",
                timeout=120_000,
            )
            first.append(page.evaluate("performance.now()"))
            search = page.locator("input[placeholder*='metrics.']").first
            search.fill(MLFLOW_FILTER)
            t0 = page.evaluate("performance.now()")
            search.press("Enter")
            # MLflow pages its table by 100 too ("100 matching runs", Load more): the search is
            # done when its first row is the newest matching run
            page.wait_for_function(
                '[...document.querySelectorAll(\'.ag-row[row-index="0"] a[href*="/runs/"]\')]'
                f".some(a => a.textContent === {first_match!r})",
                timeout=120_000,
            )
            filt.append(page.evaluate("performance.now()") - t0)
            page.close()
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(f"{runs_url}?compareRunsMode=CHART")
            page.wait_for_function(
                "document.querySelectorAll('.js-plotly-plot .scatterlayer .trace').length > 0",
                timeout=120_000,
            )
            chart.append(page.evaluate("performance.now()"))
            page.close()
    finally:
        server.stop()
    return {"mlflow_version": mlflow_peer.version(), "mlflow_runs": runs,
            "mlflow_fill_s": round(fill_s, 1), "mlflow_first_screen_ms": median_ms(first),
            "mlflow_filter_metric_ms": median_ms(filt), "mlflow_chart_ms": median_ms(chart)}  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--peer-runs", type=int, default=1_000)
    ap.add_argument("--no-peer", action="store_true", help="measure anycost only")
    a = ap.parse_args()
    if a.runs < 200 or a.peer_runs < 1:
        print("error: --runs must be >= 200 (two pages) and --peer-runs >= 1", file=sys.stderr)
        return 2
    print(json.dumps(measure(a.runs, a.peer_runs, a.no_peer)))
    return 0


def measure(runs: int, peer_runs: int, no_peer: bool) -> dict:
    """Every figure of the docstring for ``runs`` runs (and the peer's ``peer_runs``)."""
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="anycost-runs-page-") as tmp:
        work = Path(tmp)
        data = work / "data"
        data.mkdir()
        log(f"storing {runs} runs × {KEYS} keys × {POINTS} points ...")
        fill_s = fill_store(data, runs)
        matches = {text: expected_count(data, text) for text in (FILTER, METRIC_FILTER)}
        log(f"  stored in {fill_s:.0f} s; the filters match {matches}")
        server = ServerProcess.start(data, timeout=120)
        result: dict = {"runs": runs, "keys": KEYS, "fill_s": round(fill_s, 1),
                        "filter": FILTER, "filter_matches": matches[FILTER],
                        "metric_filter_matches": matches[METRIC_FILTER]}  # fmt: skip
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            try:
                result.update(measure_anycost(browser, server.url, runs, matches))
            finally:
                server.stop()
            log(f"anycost: {result}")
            if not no_peer:
                # the peer's store holds runs 0 … peer_runs−1 of the same workload
                newest = max(i for i in range(peer_runs) if run_fields(i)[1]["eval/reward"] > 0.5)
                result.update(
                    measure_mlflow(browser, work / "mlflow", peer_runs, f"run-{newest:05d}")
                )
                result["first_screen_ratio_mlflow_over_anycost"] = round(
                    result["mlflow_first_screen_ms"] / result["first_screen_ms"], 2
                )
                result["filter_ratio_mlflow_over_anycost"] = round(
                    result["mlflow_filter_metric_ms"] / result["filter_metric_ms"], 2
                )
            browser.close()
    return result


if __name__ == "__main__":
    sys.exit(main())
