"""The dashboard in real headless Chromium against a real server: what a user sees in each view
must equal what the store holds, and a point stored for an open run must show up in its chart."""

from __future__ import annotations

import re
import statistics
import time
from pathlib import Path
from typing import Any

import pytest
from dashhelpers import Dashboard
from support.jobs import wait_for
from support.patience import patient

# slow: a real `anycost serve` and Chromium
pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]


def api_runs(d: Dashboard, **params: Any) -> list[dict[str, Any]]:
    res = d.api.get("/api/runs", params={"limit": 1000, **params})
    res.raise_for_status()
    return res.json()["data"]


def latest(run: dict[str, Any], key: str) -> float:
    return float(run["summary"][key]["latest"])


def fmt_num(v: float) -> str:
    """The dashboard's number format (frontend/src/lib/format.ts fmtNum) for finite values."""
    a = abs(v)
    if a and (a >= 1e5 or a < 1e-3):
        mant, exp = f"{v:.2e}".split("e")
        return f"{mant}e{int(exp):+d}"
    return f"{v:.{1 if a >= 100 else 3}f}"


def fmt(v: float) -> str:
    """The dashboard's number format for values in [1e-3, 100)."""
    return f"{v:.3f}"


def row_count(page) -> int:
    return page.locator(".runs-table tbody tr[data-run-id]").count()


def test_runs_table_filters_sorts_and_exports(page, dashboard: Dashboard) -> None:
    page.goto(f"{dashboard.url}/runs")
    total = len(api_runs(dashboard))
    page.wait_for_function(
        f"document.querySelectorAll('.runs-table tbody tr[data-run-id]').length === {total}"
    )
    # Headline columns show the summary's latest eval reward for each run.
    first = api_runs(dashboard)[0]
    cell = page.locator(f'tr[data-run-id="{first["id"]}"] td[data-col="h:reward"]')
    assert cell.inner_text() == fmt(latest(first, "eval/reward"))

    page.select_option("select[name=method]", "constrained")
    want = len(api_runs(dashboard, method="constrained"))
    page.wait_for_function(
        f"document.querySelectorAll('.runs-table tbody tr[data-run-id]').length === {want}"
    )
    assert "method=constrained" in page.url

    page.fill("input[name=q]", "cheetah")
    want = len(api_runs(dashboard, method="constrained", q="cheetah"))
    page.wait_for_function(
        f"document.querySelectorAll('.runs-table tbody tr[data-run-id]').length === {want}"
    )
    assert 0 < want < total
    for method in page.locator('.runs-table tbody td[data-col="p:method"]').all_inner_texts():
        assert method == "constrained"

    # The CSV link exports exactly the filtered runs.
    href = page.get_attribute("a[download='runs.csv']", "href")
    assert "method=constrained" in href and "q=cheetah" in href
    csv_lines = dashboard.api.get(href).text.strip().splitlines()
    assert len(csv_lines) == want + 1

    # Param filter and sorting by a metric column.
    page.fill("input[name=q]", "")
    page.select_option("select[name=method]", "")
    page.fill("input[name=param]", "alpha=0.001")
    page.press("input[name=param]", "Enter")
    want = len(api_runs(dashboard, **{"param.alpha": "0.001"}))
    page.wait_for_function(
        f"document.querySelectorAll('.runs-table tbody tr[data-run-id]').length === {want}"
    )
    assert want >= 2
    page.click('th[data-col="h:penalty"]')  # sorted by the server: the page reloads in order
    penalties = lambda: [  # noqa: E731
        float(t) for t in page.locator('td[data-col="h:penalty"]').all_inner_texts()
    ]
    wait_for(lambda: penalties() == sorted(penalties()) and len(penalties()) == want, 10,
             "the rows sorted by penalty")  # fmt: skip
    page.click('th[data-col="h:penalty"]')  # and descending
    wait_for(lambda: penalties() == sorted(penalties(), reverse=True), 10, "descending")

    # Selecting runs leads to Compare with those runs.
    page.fill("input[name=param]", "")
    page.press("input[name=param]", "Enter")
    page.wait_for_function(
        f"document.querySelectorAll('.runs-table tbody tr[data-run-id]').length === {total}"
    )
    ids = [r.id for r in dashboard.runs[:3]]
    for i in ids:
        page.check(f'input[aria-label="select run {i}"]')
    page.click("a.button.primary")
    page.wait_for_url("**/compare?**")
    assert (
        f"ids={'%2C'.join(map(str, ids))}" in page.url
        or f"ids={','.join(map(str, ids))}" in page.url
    )


def test_run_chart_gains_points_live(page, dashboard: Dashboard) -> None:
    live = next(r for r in dashboard.runs if r.task == "humanoid-stand")
    page.goto(f"{dashboard.url}/runs/{live.id}")
    # the run's provenance, as stored
    params = dashboard.api.get(f"/api/runs/{live.id}").json()["params"]
    page.click(".provenance summary")  # folded until asked for
    commit = page.locator('.provenance tr[data-key="git_commit"] td')
    assert commit.inner_text() == params["provenance.git_commit"]
    assert "--seed 0" in page.locator('.provenance tr[data-key="command"] td').inner_text()
    assert page.locator('.provenance tr[data-key="started"]').count() == 1
    card = page.locator('.chart-card[data-key="eval/reward"]')
    card.locator("canvas").wait_for()
    before = int(card.get_attribute("data-points"))
    stored = dashboard.api.get(
        f"/api/runs/{live.id}/metrics", params={"keys": "eval/reward"}
    ).json()
    assert before == len(stored["series"]["eval/reward"]["step"])
    # The bound from the config is drawn on the reward chart; the NaN point does not break charts.
    assert "bound 0.9" in card.inner_text()
    page.locator('.chart-card[data-key="train/policy_loss"] canvas').wait_for()
    # The sections follow the metric prefixes.
    groups = page.locator("details.section").evaluate_all("els => els.map(e => e.dataset.group)")
    assert groups[:2] == ["eval", "eval/sampled"] and "lagrange" in groups and "train" in groups

    t0 = time.monotonic()
    res = dashboard.api.post(
        f"/api/runs/{live.id}/metrics",
        json={"eval/reward": {"step": [30_000], "value": [0.97], "wall_time": [time.time()]}},
    )
    assert res.json()["written"] == 1
    # Drawn live, without a reload: the wait's timeout is the bound (a timing assertion tighter
    # than that would measure the machine's load, not the dashboard).
    page.wait_for_function(
        f"document.querySelector('.chart-card[data-key=\"eval/reward\"]').dataset.points === '{before + 1}'",
        timeout=patient(5000),
    )
    elapsed = time.monotonic() - t0
    print(f"live point drawn after {elapsed * 1000:.0f} ms")
    assert page.locator('td[data-latest="reward"]').inner_text() == "0.970"
    # An artifact stored while the page is open is listed with a download link.
    res = dashboard.api.post(
        f"/api/runs/{live.id}/artifacts",
        files={"file": ("step_30000.pt", b"weights")},
        data={"kind": "checkpoint", "path": "checkpoints/step_30000.pt", "step": "30000"},
    )
    assert res.status_code in (200, 201), res.text
    link = page.locator('a[href$="/files/checkpoints/step_30000.pt"]')
    link.wait_for(timeout=5000)
    assert dashboard.api.get(link.get_attribute("href")).content == b"weights"
    # A key the page has not seen yet gets its own chart.
    dashboard.api.post(
        f"/api/runs/{live.id}/metrics", json={"critic/q_reward": {"step": [30_000], "value": [1.5]}}
    )
    page.locator('.chart-card[data-key="critic/q_reward"] canvas').wait_for(timeout=5000)


def x_range(page, key: str) -> tuple[float, float]:
    return tuple(
        page.locator(f'.chart-card[data-key="{key}"] .chart-el').evaluate(
            "el => [el.uplot.scales.x.min, el.uplot.scales.x.max]"
        )
    )


def test_run_charts_zoom_together(page, dashboard: Dashboard) -> None:
    run = dashboard.runs[0]
    page.goto(f"{dashboard.url}/runs/{run.id}?smooth=0")
    page.locator('.chart-card[data-key="eval/penalty"] canvas').wait_for()
    full = x_range(page, "eval/penalty")
    over = page.locator('.chart-card[data-key="eval/reward"] .u-over')
    over.scroll_into_view_if_needed()  # as a user scrolls to the chart before dragging on it
    box = over.bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + box["width"] * 0.3, y)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] * 0.6, y, steps=5)
    page.mouse.up()
    zoomed = x_range(page, "eval/penalty")
    assert full[0] < zoomed[0] < zoomed[1] < full[1]
    assert x_range(page, "eval/reward") == pytest.approx(zoomed)
    assert x_range(page, "train/policy_loss") == pytest.approx(zoomed)
    page.locator('.chart-card[data-key="eval/penalty"] .u-over').dblclick()
    assert x_range(page, "eval/reward") == pytest.approx(full)
    # With smoothing 0 the chart's line is the raw data: the stored values, NaN as a gap.
    ys = page.locator('.chart-card[data-key="train/policy_loss"] .chart-el').evaluate(
        "el => el.uplot.data[2]"
    )
    stored = dashboard.api.get(
        f"/api/runs/{run.id}/metrics", params={"keys": "train/policy_loss"}
    ).json()
    values = stored["series"]["train/policy_loss"]["value"]
    assert "nan" in values
    assert ys == [None if v == "nan" else pytest.approx(v) for v in values]


def test_compare_seed_band_matches_store(page, dashboard: Dashboard) -> None:
    ids = [
        r.id
        for r in dashboard.runs
        if r.task == "cartpole-swingup" and r.method in ("constrained", "unconstrained")
    ]
    page.goto(f"{dashboard.url}/compare?ids={','.join(map(str, ids))}&group=method")
    cell = page.locator('tr[data-group="method=constrained"] td[data-key="eval/reward"]')
    cell.wait_for()
    runs = [r for r in api_runs(dashboard) if r["id"] in ids and r["method"] == "constrained"]
    values = [latest(r, "eval/reward") for r in runs]
    assert int(cell.get_attribute("data-n")) == len(values) == 3
    # the params that set the runs apart, and only those: one column per run
    diff = page.locator(".params-diff")
    assert {"method", "seed", "bound"} <= set(
        diff.locator("tr[data-param]").evaluate_all("els => els.map(e => e.dataset.param)")
    )
    assert diff.locator('tr[data-param="task"]').count() == 0  # the same in every run
    assert diff.locator('tr[data-param="method"] td').count() == len(ids)
    assert float(cell.get_attribute("data-mean")) == pytest.approx(
        statistics.fmean(values), abs=1e-12
    )
    assert float(cell.get_attribute("data-std")) == pytest.approx(
        statistics.pstdev(values), abs=1e-12
    )
    assert (
        cell.inner_text() == f"{fmt(statistics.fmean(values))} ± {fmt(statistics.pstdev(values))}"
    )
    chart = page.locator('.chart-card[data-key="eval/reward"]')
    chart.locator("canvas").wait_for()
    assert int(chart.get_attribute("data-bands")) == 2  # one ± std band per method
    page.select_option("select[name=band]", "ci95")  # the 95 % CI of the mean instead
    page.wait_for_url("**band=ci95**")
    chart.locator("canvas").wait_for()
    assert int(page.locator('.chart-card[data-key="eval/reward"]').get_attribute("data-bands")) == 2
    assert "n=3" in chart.inner_text()

    # Without grouping every run is its own curve, no band.
    page.select_option("select[name=group]", "")
    page.wait_for_function(
        "document.querySelector('.chart-card[data-key=\"eval/reward\"]').dataset.bands === '0'"
    )
    assert page.locator(".compare-table tbody tr").count() == len(ids)
    # Each smoothed curve lies over its faint raw curve, whose last point is the table's value.
    raw_last = chart.locator(".chart-el").evaluate(
        """el => el.uplot.series.flatMap((s, i) => String(s.label).endsWith(" raw")
          ? [el.uplot.data[i].filter(v => v !== null).at(-1)] : [])"""
    )
    stored_latest = [latest(r, "eval/reward") for r in api_runs(dashboard) if r["id"] in ids]
    assert sorted(raw_last) == pytest.approx(sorted(stored_latest), abs=1e-9)


def _frontier(points: list[tuple[float, float, int]]) -> set[int]:
    return {
        i
        for x, y, i in points
        if not any((x2 <= x and y2 >= y) and (x2 < x or y2 > y) for x2, y2, _ in points)
    }


def test_pareto_frontier_hover_click_and_live(page, dashboard: Dashboard) -> None:
    page.goto(f"{dashboard.url}/pareto?task=cartpole-swingup")
    page.locator(".pareto-plot canvas").wait_for()
    runs = [
        r for r in api_runs(dashboard, task="cartpole-swingup") if "eval/penalty" in r["summary"]
    ]
    pts = [(latest(r, "eval/penalty"), latest(r, "eval/reward"), r["id"]) for r in runs]
    rows = page.locator(".pareto-table tbody tr")
    assert rows.count() == len(pts)
    shown_front = {
        int(i)
        for i in page.locator(".pareto-table tr.frontier").evaluate_all(
            "els => els.map(e => e.dataset.runId)"
        )
    }
    assert shown_front == _frontier(pts)
    for x, y, i in pts:
        tds = page.locator(f'.pareto-table tr[data-run-id="{i}"] td.num')
        assert float(tds.nth(0).get_attribute("data-value")) == pytest.approx(x)
        assert float(tds.nth(1).get_attribute("data-value")) == pytest.approx(y)

    # Hover the best-reward point: the card names the run; click opens it.
    x, y, rid = max(pts, key=lambda p: p[1])
    pos = page.locator(".pareto-plot").evaluate(
        "(el, [x, y]) => { const u = el.uplot, r = u.over.getBoundingClientRect();"
        " return [r.left + u.valToPos(x, 'x'), r.top + u.valToPos(y, 'y')]; }",
        [x, y],
    )
    page.mouse.move(pos[0], pos[1])
    tip = page.locator(".tooltip")
    tip.wait_for(state="visible")
    assert f"#{rid}" in tip.inner_text()

    # Live: a new evaluated run that dominates everything appears and takes the frontier.
    from dashboard_seed import create_run

    new = create_run(
        dashboard.api, "cartpole-swingup", "constrained", 7, bound=0.9, status="running"
    )
    page.wait_for_function(
        f"document.querySelectorAll('.pareto-table tbody tr').length === {len(pts) + 1}",
        timeout=patient(5000),
    )
    dashboard.api.post(
        f"/api/runs/{new.id}/metrics",
        json={
            "eval/penalty": {"step": [30_000], "value": [0.01]},
            "eval/reward": {"step": [30_000], "value": [0.99]},
        },
    )
    page.wait_for_function(
        "() => { const f = [...document.querySelectorAll('.pareto-table tr.frontier')];"
        f" return f.length === 1 && f[0].dataset.runId === '{new.id}'; }}",
        timeout=patient(5000),
    )
    pos = page.locator(".pareto-plot").evaluate(
        "el => { const u = el.uplot, r = u.over.getBoundingClientRect();"
        " return [r.left + u.valToPos(0.01, 'x'), r.top + u.valToPos(0.99, 'y')]; }"
    )
    page.mouse.click(pos[0], pos[1])
    page.wait_for_url(f"**/runs/{new.id}")
    dashboard.api.patch(f"/api/runs/{new.id}", json={"status": "failed"})


def test_tables_match_store(page, dashboard: Dashboard) -> None:
    page.goto(f"{dashboard.url}/tables")
    page.locator("#table1 tbody tr").first.wait_for()
    done = api_runs(dashboard, status="succeeded")

    def mean_of(runs: list[dict[str, Any]], key: str) -> float:
        return statistics.fmean(latest(r, key) for r in runs)

    cart = [r for r in done if r["task"] == "cartpole-swingup"]
    for window, sub in (("full", "full"), ("last_half", "last half")):
        row = page.locator(f'#table1 tr[data-row="cartpole-swingup"][data-window="{sub}"]')
        penalties = {}
        for method in ("constrained", "unconstrained", "original"):
            mine = [r for r in cart if r["method"] == method]
            cell = row.locator(f'td[data-col="{method}"]')
            r_mean = mean_of(mine, f"eval/sampled/reward_{window}")
            p_mean = mean_of(mine, f"eval/sampled/penalty_{window}")
            penalties[method] = p_mean
            assert float(cell.get_attribute("data-reward")) == pytest.approx(r_mean, abs=1e-12)
            assert float(cell.get_attribute("data-penalty")) == pytest.approx(p_mean, abs=1e-12)
            assert cell.locator(".ours").inner_text().startswith(f"{fmt(r_mean)} / {fmt(p_mean)}")
            assert int(cell.get_attribute("data-n")) == len(mine)
        best = min(penalties, key=penalties.get)
        assert row.locator("td.best").get_attribute("data-col") == best
    # The paper's numbers sit beside the user's.
    assert (
        "paper 0.891 / 0.302"
        in page.locator(
            '#table1 tr[data-row="cartpole-swingup"][data-window="full"] td[data-col="constrained"]'
        ).inner_text()
    )

    # Table II: clipped-penalty α=0.001 at target 0.1, averaged over seeds.
    clipped = [
        r for r in done if r["method"] == "clipped-penalty" and r["config"].get("target") == 0.1
    ]
    cell = page.locator('#table2 tr[data-row="0.1"] td[data-col="alpha=0.001"]')
    assert float(cell.get_attribute("data-delta")) == pytest.approx(
        mean_of(clipped, "eval/sampled/overshoot")
    )
    assert float(cell.get_attribute("data-penalty")) == pytest.approx(
        mean_of(clipped, "eval/sampled/penalty_settled")
    )
    # Its unbounded row (∞, the fixed penalty) reports the actual velocity, not v − target.
    unbounded = [
        r for r in done if r["task"] == "cheetah-velocity" and r["method"] == "fixed-penalty"
    ]
    cell = page.locator('#table2 tr[data-row="∞"] td[data-col="alpha=0.001"]')
    assert float(cell.get_attribute("data-delta")) == pytest.approx(
        mean_of(unbounded, "eval/sampled/velocity")
    )
    # Table III: the conditional run's per-target evaluation.
    cond = [r for r in done if r["config"].get("target_range")]
    cell = page.locator('#table3 tr[data-row="0.5"] td[data-col="constrained"]')
    assert float(cell.get_attribute("data-penalty")) == pytest.approx(
        mean_of(cond, "eval/sampled/z=0.5/penalty_settled")
    )

    # CSV export of Table I.
    with page.expect_download() as dl:
        page.click("#table1 button")
    text = Path(dl.value.path()).read_text()
    assert text.startswith("row,window,constrained reward mean")


def test_dark_mode_follows_the_system(browser, dashboard: Dashboard) -> None:
    ctx = browser.new_context(viewport={"width": 1280, "height": 800}, color_scheme="dark")
    ctx.set_default_timeout(patient(30_000))
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    pg.goto(f"{dashboard.url}/runs/{dashboard.runs[0].id}")
    pg.locator(".chart-card canvas").first.wait_for()
    bg = pg.evaluate("getComputedStyle(document.body).backgroundColor")
    rgb = [int(c) for c in bg[bg.index("(") + 1 : bg.index(")")].split(",")[:3]]
    assert sum(rgb) < 120, bg
    ctx.close()
    assert not errors


def test_a_run_with_one_evaluation_shows_its_point(page, dashboard: Dashboard) -> None:
    # A short job logs one evaluation: its charts must show a dot, not an empty plot.
    run = dashboard.api.post(
        "/api/runs",
        json={"name": "one-eval", "task": "cartpole-swingup", "method": "constrained",
              "config": {"task": "cartpole-swingup", "bound": 0.9}, "status": "succeeded"},
    ).json()  # fmt: skip
    dashboard.api.post(
        f"/api/runs/{run['id']}/metrics",
        json={"eval/reward": {"step": [4000], "value": [0.21], "wall_time": [time.time()]}},
    ).raise_for_status()
    page.goto(f"{dashboard.url}/runs/{run['id']}")
    card = page.locator('.chart-card[data-key="eval/reward"]')
    card.locator("canvas").wait_for()
    # Opaque pixels around the point's position with the smoothed series shown and hidden:
    # the difference is the dot a user sees.
    drawn = card.evaluate(
        """async c => {
          const frame = () => new Promise(r => requestAnimationFrame(() => setTimeout(r, 0)));
          const find = n => n.uplot ?? [...n.children].map(find).find(Boolean);
          const u = find(c);
          const si = u.series.findIndex(s => String(s.label).startsWith("EMA"));
          const x = Math.round(u.valToPos(u.data[0][0], "x", true));
          const y = Math.round(u.valToPos(u.data[si][0], "y", true));
          const opaque = () => [...u.ctx.getImageData(x - 4, y - 4, 9, 9).data]
            .filter((v, i) => i % 4 === 3 && v > 0).length;
          const shown = opaque();
          u.setSeries(si, { show: false });
          await frame();  // uPlot redraws in a microtask after setSeries
          const hidden = opaque();
          u.setSeries(si, { show: true });
          await frame();
          return [shown, hidden, opaque()];
        }"""
    )
    assert drawn[0] > drawn[1] and drawn[2] == drawn[0], (
        f"no dot drawn at the single evaluation (opaque px {drawn})"
    )


def test_run_page_drops_points_a_resumed_trainer_rewound(page, dashboard: Dashboard) -> None:
    run = dashboard.api.post("/api/runs", json={"name": "rewound", "status": "running"}).json()
    steps = list(range(0, 100, 10))
    body = {"eval/reward": {"step": steps, "value": [s / 100 for s in steps]}}
    dashboard.api.post(f"/api/runs/{run['id']}/metrics", json=body).raise_for_status()
    page.goto(f"{dashboard.url}/runs/{run['id']}")
    card = '.chart-card[data-key="eval/reward"]'
    page.locator(f"{card} canvas").wait_for()
    points = f"document.querySelector('{card}').dataset.points"
    page.wait_for_function(f"{points} === '10'", timeout=patient(5000))
    # the trainer resumed from its checkpoint at step 40: the stream says resync, the page refetches
    res = dashboard.api.post(f"/api/runs/{run['id']}/metrics/rewind", json={"after_step": 40})
    assert res.json() == {"discarded": 5}
    page.wait_for_function(f"{points} === '5'", timeout=patient(5000))
    again = {"eval/reward": {"step": [50], "value": [0.25]}}  # step 50, logged again
    dashboard.api.post(f"/api/runs/{run['id']}/metrics", json=again).raise_for_status()
    page.wait_for_function(f"{points} === '6'", timeout=patient(5000))
    assert page.locator('td[data-latest="reward"]').inner_text() == "0.250"


def test_tags_notes_and_delete_from_the_run_page(page, dashboard: Dashboard) -> None:
    api = dashboard.api
    run = api.post("/api/runs", json={"name": "to-curate", "tags": ["draft"]}).json()
    api.patch(f"/api/runs/{run['id']}", json={"status": "succeeded"})
    stored = lambda: api.get(f"/api/runs/{run['id']}").json()  # noqa: E731
    page.goto(f"{dashboard.url}/runs/{run['id']}")

    page.fill("input[name=add-tag]", "keep")
    page.press("input[name=add-tag]", "Enter")
    page.locator('.tag[data-tag="keep"]').wait_for()
    page.click('.tag[data-tag="draft"] .chip-x')
    page.locator('.tag[data-tag="draft"]').wait_for(state="detached")
    assert stored()["tags"] == ["keep"]

    page.fill("textarea[name=notes]", "diverged at 40k")
    page.click("button[name=save-notes]")
    wait_for(lambda: stored()["notes"] == "diverged at 40k", 10, "the notes to be saved")

    asked: list[str] = []
    page.once("dialog", lambda d: (asked.append(d.message), d.accept()))
    page.click("button[name=delete-run]")
    page.wait_for_url(f"{dashboard.url}/runs")
    assert "cannot be undone" in asked[0] and f"#{run['id']}" in asked[0]
    assert api.get(f"/api/runs/{run['id']}").status_code == 404

    # a run that is still training cannot be deleted from its page
    live = next(r for r in dashboard.runs if r.task == "humanoid-stand")
    page.goto(f"{dashboard.url}/runs/{live.id}")
    assert page.locator("button[name=delete-run]").is_disabled()


def test_a_script_run_that_failed_says_why_and_shows_its_logged_params(
    page, dashboard: Dashboard
) -> None:
    import anycost

    with pytest.raises(RuntimeError), anycost.start_run(
        name="script-fails", experiment="scripts", config={"lr": 0.01},
        tracking_uri=dashboard.url, system_metrics_every=None,
    ) as run:  # fmt: skip
        run.log_params({"data": {"points": 256}})
        run.log_metric("loss", 1.5)
        raise RuntimeError("diverged at step 5")
    run_id = run.id
    assert dashboard.api.get(f"/api/runs/{run_id}").json()["status"] == "failed"
    try:
        page.goto(f"{dashboard.url}/runs/{run_id}")
        reason = page.locator(".run-ended")
        reason.wait_for()
        assert "failed" in reason.inner_text() and "diverged at step 5" in reason.inner_text()
        config = page.locator(".config-card .kv-scroll table.kv")
        wait_for(lambda: "data.points" in config.inner_text(), 10, "the logged param")
        assert "256" in config.locator("tr", has_text="data.points").inner_text()
        assert "lr" in config.inner_text()
        assert "experiment scripts" in page.locator(".run-header .meta").inner_text()
        # a script's run: no trainer rollouts, viewers or evaluation to offer
        assert page.locator(".rerun-card").is_hidden() and page.locator(".viser-card").is_hidden()
        assert not page.get_by_text("No evaluation yet.").is_visible()
    finally:
        dashboard.api.delete(f"/api/runs/{run_id}")


def test_filter_by_tag_then_tag_and_delete_the_selection(page, dashboard: Dashboard) -> None:
    api = dashboard.api
    made = [api.post("/api/runs", json={"name": f"batch-{i}", "tags": ["batch"]}).json() for i in range(3)]  # fmt: skip
    for r in made[:2]:
        api.patch(f"/api/runs/{r['id']}", json={"status": "succeeded"})
    training = made[2]  # still "running": a bulk delete leaves it

    page.goto(f"{dashboard.url}/runs?tag=batch")
    rows = page.locator(".runs-table tbody tr[data-run-id]")
    page.wait_for_function(
        "document.querySelectorAll('.runs-table tbody tr[data-run-id]').length === 3"
    )
    assert sorted(int(i) for i in rows.evaluate_all("els => els.map(e => e.dataset.runId)")) == [
        r["id"] for r in made
    ]
    for r in made:
        page.check(f'.runs-table tr[data-run-id="{r["id"]}"] input[type=checkbox]')
    assert page.locator(".bulk-bar").inner_text().startswith("3 selected")

    page.once("dialog", lambda d: d.accept("reviewed"))
    page.click("button[name=bulk-tag]")
    page.locator(".bulk-note", has_text="tagged 3 runs").wait_for()
    assert all(
        api.get(f"/api/runs/{r['id']}").json()["tags"] == ["batch", "reviewed"] for r in made
    )

    asked: list[str] = []
    page.once("dialog", lambda d: (asked.append(d.message), d.accept()))
    page.click("button[name=bulk-delete]")
    page.locator(".bulk-note", has_text="deleted 2 runs").wait_for()
    assert "Delete 2 runs" in asked[0] and "1 still queued or training stay" in asked[0]
    assert [api.get(f"/api/runs/{r['id']}").status_code for r in made] == [404, 404, 200]
    page.wait_for_function(
        "document.querySelectorAll('.runs-table tbody tr[data-run-id]').length === 1"
    )
    api.delete(f"/api/runs/{training['id']}")  # the other tests' data set as it was


@pytest.mark.allow_console("status of 422 (Unprocessable Entity)")  # the refused filter's request
def test_filter_language_and_archive_from_the_runs_page(page, dashboard: Dashboard) -> None:
    api = dashboard.api
    made = [
        api.post("/api/runs", json={"name": f"grid-{a}", "experiment": "filter-lang",
                                    "config": {"alpha": a}}).json()
        for a in (1e-4, 1e-3, 0.1)
    ]  # fmt: skip
    small = [r["id"] for r in made[:2]]
    shown = lambda: sorted(  # noqa: E731
        int(i)
        for i in page.locator(".runs-table tbody tr[data-run-id]").evaluate_all(
            "els => els.map(e => e.dataset.runId)"
        )
    )
    page.goto(f"{dashboard.url}/runs")
    page.fill("input[name=filter]", "experiment = filter-lang and params.alpha < 0.01")
    page.press("input[name=filter]", "Enter")
    wait_for(lambda: shown() == small, 10, "the filtered rows")
    assert "filter=experiment" in page.url  # the filter is in the link a user shares

    page.fill("input[name=filter]", "experiment = filter-lang and params.alpha < small")
    page.press("input[name=filter]", "Enter")
    error = page.locator(".filter-error")
    error.wait_for()
    assert error.inner_text() == ("Filter: params.alpha < needs a number, not 'small' at column 45")

    page.fill("input[name=filter]", "experiment = filter-lang")
    page.press("input[name=filter]", "Enter")
    wait_for(lambda: len(shown()) == 3, 10, "all three runs")
    assert error.is_hidden()
    page.check(f'.runs-table tr[data-run-id="{made[0]["id"]}"] input[type=checkbox]')
    page.click("button[name=bulk-archive]")
    page.locator(".bulk-note", has_text="archived 1 run").wait_for()
    wait_for(lambda: shown() == sorted(r["id"] for r in made[1:]), 10, "the archived run to go")
    # the hidden run left the selection: Compare does not open a run the table no longer shows
    assert page.locator("a.button.primary").inner_text() == "Compare"
    assert api.get(f"/api/runs/{made[0]['id']}").json()["archived_at"]

    page.select_option("select[name=archived]", "include")
    wait_for(lambda: len(shown()) == 3, 10, "the archived run shown again")
    row = page.locator(f'.runs-table tr[data-run-id="{made[0]["id"]}"]')
    assert row.locator(".badge.archived").inner_text() == "archived"

    page.goto(f"{dashboard.url}/runs/{made[0]['id']}")  # restored from its own page
    page.click("button[name=restore-run]")
    page.locator("button[name=archive-run]").wait_for()
    assert api.get(f"/api/runs/{made[0]['id']}").json()["archived_at"] is None
    for r in made:  # the other tests' data set as it was
        api.delete(f"/api/runs/{r['id']}")


def test_compare_parallel_coordinates_brush_and_a_metric_as_x(page, dashboard: Dashboard) -> None:
    runs = [r for r in dashboard.runs
            if r.task == "cartpole-swingup" and r.method in ("constrained", "unconstrained")]  # fmt: skip
    ids = [r.id for r in runs]
    page.goto(f"{dashboard.url}/compare?ids={','.join(map(str, ids))}&group=")
    rows = page.locator(".compare-table tbody tr")
    page.wait_for_function(
        f"document.querySelectorAll('.compare-table tbody tr').length === {len(ids)}"
    )
    axis = page.locator('.pc-hit[data-axis="param:method"]')
    assert page.locator('.pc-hit[data-axis="metric:eval/reward"]').count() == 1
    # brush the top half of the method axis: "unconstrained" sorts after "constrained", on top
    box = axis.bounding_box()
    assert box is not None
    x = box["x"] + box["width"] / 2
    page.mouse.move(x, box["y"] + 2)
    page.mouse.down()
    page.mouse.move(x, box["y"] + box["height"] * 0.3, steps=5)
    page.mouse.move(x, box["y"] + box["height"] * 0.45, steps=5)
    page.mouse.up()
    unconstrained = sum(r.method == "unconstrained" for r in runs)
    wait_for(lambda: rows.count() == unconstrained, 10, "the table to keep the brushed runs")
    assert page.locator(".pc-status").inner_text() == (
        f"{unconstrained} of {len(ids)} runs kept by the brushes"
    )
    assert all("unconstrained" in t for t in rows.locator("td:first-child").all_inner_texts())
    page.click("button[name=clear-brushes]")
    wait_for(lambda: rows.count() == len(ids), 10, "every run back")

    # the reward against the penalty: each point is a run's (penalty, reward) at one evaluation
    page.select_option("select[name=x]", "metric:eval/penalty")
    page.wait_for_url("**xkey=eval%2Fpenalty**")
    chart = page.locator('.chart-card[data-key="eval/reward"] .chart-el')
    page.wait_for_function(
        '() => { const el = document.querySelector(\'.chart-card[data-key="eval/reward"] '
        ".chart-el'); return el && el.uplot && el.uplot.series[0].label === 'eval/penalty'; }"
    )
    xs = chart.evaluate("el => Array.from(el.uplot.data[0])")
    series = dashboard.api.get(
        "/api/metrics", params={"run_ids": ",".join(map(str, ids)), "keys": "eval/penalty"}
    ).json()["runs"]
    stored = sorted({v for s in series.values() for v in s["eval/penalty"]["value"]})
    assert xs == pytest.approx(stored, abs=1e-12)
    page.check("input[name=logx]")
    page.wait_for_url("**logx=1**")
    page.wait_for_function(
        "() => document.querySelector('.chart-card[data-key=\"eval/reward\"] .chart-el')"
        ".uplot.scales.x.distr === 3"
    )


def test_runs_are_paged_and_sorted_by_the_server(page, dashboard: Dashboard) -> None:
    api = dashboard.api
    made = [api.post("/api/runs", json={"experiment": "paging", "name": f"p{i:03d}",
                                        "config": {"alpha": (i * 7) % 130}}).json()["id"]
            for i in range(130)]  # fmt: skip
    try:
        page.goto(f"{dashboard.url}/runs?filter=experiment%20%3D%20paging")
        info = page.locator(".footer-line > span.muted").first
        wait_for(lambda: info.inner_text() == "1–100 of 130 runs", 10, "the first page")
        assert row_count(page) == 100 and "page 1 of 2" in page.locator(".pager").inner_text()
        page.click("button[name=next-page]")
        wait_for(lambda: info.inner_text() == "101–130 of 130 runs", 10, "the second page")
        ids = lambda: [
            int(i)
            for i in page.locator(".runs-table tbody tr[data-run-id]").evaluate_all(
                "els => els.map(e => e.dataset.runId)"
            )
        ]  # noqa: E731, E501
        assert ids() == sorted(made, reverse=True)[100:]  # newest first, the oldest 30 here
        assert "page=1" in page.url
        # a sort by a param orders all 130 runs, not the page in hand: back to page 1
        page.click('th[data-col="p:alpha"]')
        wait_for(lambda: info.inner_text() == "1–100 of 130 runs", 10, "page 1, sorted")
        alphas = [int(t) for t in page.locator('td[data-col="p:alpha"]').all_inner_texts()]
        assert alphas == list(range(100))
    finally:
        for run_id in made:
            api.delete(f"/api/runs/{run_id}")


def test_a_metric_column_picked_shows_every_runs_latest_value(page, dashboard: Dashboard) -> None:
    """The page loads only its columns' keys: a column picked from Columns fetches its key, and
    each cell then equals the store's latest value (the key list names every key of the page)."""
    listed = dashboard.api.get("/api/runs", params={"limit": 100, "order_by": "-id"}).json()
    key = "train/policy_loss"  # a training curve: no column shows it by default
    assert key in listed["metric_keys"]
    have = {r["id"]: latest(r, key) for r in listed["data"] if key in r["summary"]}
    assert have, f"no run of the page logged {key}"
    page.goto(f"{dashboard.url}/runs")
    page.wait_for_function(
        "document.querySelectorAll('.runs-table tbody tr[data-run-id]').length > 0"
    )
    assert page.locator(f'td[data-col="m:{key}"]').count() == 0
    page.click("details.dropdown > summary:has-text('Columns')")
    page.locator("label.check").filter(has_text=re.compile(f"^{re.escape(key)}$")).locator(
        "input"
    ).check()
    run_id, value = next(iter(have.items()))
    cell = page.locator(f'tr[data-run-id="{run_id}"] td[data-col="m:{key}"]')
    wait_for(lambda: cell.count() == 1 and cell.inner_text() != "–", 10, f"the {key} column")
    assert cell.inner_text() == fmt_num(value)


def test_compare_view_presets_draw_fig4(page, dashboard: Dashboard) -> None:
    ids = [r.id for r in dashboard.runs if r.task == "cheetah-velocity"]
    page.goto(f"{dashboard.url}/compare?ids={','.join(map(str, ids))}&group=")
    page.locator("select[name=view]").wait_for()
    page.select_option("select[name=view]", "fig4b")  # the reward–penalty trajectory
    page.wait_for_url("**xkey=eval%2Fsampled%2Fpenalty_settled**")
    assert "keys=eval%2Fsampled%2Fvelocity" in page.url
    page.wait_for_function(
        '() => { const el = document.querySelector(\'.chart-card[data-key="eval/sampled/velocity"] '
        ".chart-el'); return el && el.uplot && el.uplot.series[0].label === "
        "'eval/sampled/penalty_settled'; }"
    )
    page.select_option("select[name=view]", "fig4a")  # back to env steps
    page.wait_for_function("() => !location.search.includes('xkey=')")
    page.wait_for_function(
        '() => { const el = document.querySelector(\'.chart-card[data-key="eval/sampled/velocity"] '
        ".chart-el'); return el && el.uplot && el.uplot.series[0].label === 'step'; }"
    )
