"""Jobs in the dashboard, in real Chromium against a real server whose local executor trains:
launch a tiny job from the form and watch its run appear and its charts and log fill live, see
the API's validation error next to the field it names, cancel (and retry) a job from the table.

A server of its own (no seeded runs): the jobs here must not change the other tests' numbers.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import httpx
import pytest
from dashhelpers import serve
from support.patience import patient
from support.server import CLIENT_HEADERS

# slow: a real `anycost serve`, its trainers and Chromium
pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

# tests/trainer/test_smoke.py's flags that make a 300-step run take seconds (small networks).
TINY = {
    "steps": "300",
    "eval_every": "100",
    "eval_episodes": "1",
    "eval_max_steps": "30",
    "learning_starts": "150",
    "log_every": "50",
    "checkpoint_every": "10000",
    "policy_hidden": "32, 32",
    "critic_hidden": "32, 32",
    "batch_size": "8",
    "seq_len": "3",
    "num_samples": "4",
}
JOB_START_S = patient(
    60
)  # a trainer process imports torch and MuJoCo first: slow on a busy 2-core box


@pytest.fixture(scope="module")
def jobs_api(tmp_path_factory: pytest.TempPathFactory) -> Iterator[httpx.Client]:
    with (
        serve(tmp_path_factory.mktemp("jobs") / "data") as url,
        httpx.Client(base_url=url, headers=CLIENT_HEADERS, timeout=patient(10)) as api,
    ):
        yield api


def fill(page, values: dict[str, str]) -> None:
    page.locator("details[data-group=advanced] > summary").click()
    for name, value in values.items():
        page.fill(f"form.launch-form [name={name}]", value)


# Chromium logs every 4xx response on the console; this one is the point of the test.
@pytest.mark.allow_console("status of 422 (Unprocessable Entity)")
def test_bad_field_shows_the_api_error_next_to_it(page, jobs_api: httpx.Client) -> None:
    before = jobs_api.get("/api/jobs").json()["count"]
    page.goto(f"{jobs_api.base_url}/launch")
    # an empty field says what it trains with: the task's preset where it sets the field
    assert page.get_attribute("[name=critic_lr]", "placeholder") == "task default 0.001"
    assert page.get_attribute("[name=grad_clip]", "placeholder") == "default 40"
    page.select_option("[name=task]", "humanoid-stand")
    assert page.get_attribute("[name=critic_lr]", "placeholder") == "task default 0.0001"
    page.select_option("[name=task]", "cartpole-swingup")
    # the schema's bounds are shown under the field (TrainConfig's Field ranges)
    rng = page.locator('.field[data-field="steps"] .field-range')
    assert rng.inner_text() == "range > 0, ≤ 10000000000"
    page.fill("[name=steps]", "0")
    page.click("button[name=launch]")
    error = page.locator('.field[data-field="steps"] .field-error')
    error.wait_for()
    assert error.inner_text() == "must be > 0"
    assert "invalid" in page.get_attribute("[name=steps]", "class")

    # A cross-field check (the bound against the task's reward range) lands on its field too,
    # and the fixed field's error goes away.
    page.fill("[name=steps]", "300")
    assert page.locator('.field[data-field="steps"] .field-error').is_hidden()
    page.fill("[name=bound]", "1.5")
    page.click("button[name=launch]")
    error = page.locator('.field[data-field="bound"] .field-error')
    error.wait_for()
    assert "outside the task's reward range [0.0, 1.0]" in error.inner_text()
    # Fields a method does not use are neither shown nor sent: α only for penalty methods.
    assert page.locator('.field[data-field="alpha"]').is_hidden()
    page.select_option("[name=method]", "fixed-penalty")
    page.locator('.field[data-field="alpha"]').wait_for()
    assert page.url.endswith("/launch")
    assert jobs_api.get("/api/jobs").json()["count"] == before


def test_launch_tiny_job_and_watch_it_live(page, jobs_api: httpx.Client) -> None:
    page.goto(f"{jobs_api.base_url}/launch")
    fill(page, TINY)
    assert page.locator(".launch-bar").inner_text().endswith("1 job")
    page.click("button[name=launch]")
    page.wait_for_url("**/runs?new=*")
    run_id = int(page.url.rsplit("=", 1)[1])
    # The new run is in the table at once, marked, with its job's state.
    row = page.locator(f'.runs-table tr.new[data-run-id="{run_id}"]')
    row.wait_for(timeout=3000)
    job = jobs_api.get("/api/jobs", params={"run_id": run_id}).json()["data"][0]
    assert job["config"]["steps"] == 300 and job["config"]["policy_hidden"] == [32, 32]
    assert job["config"]["retrace"] is False  # a boolean left unset: cartpole's preset, not True
    assert row.get_attribute("data-job-state") in ("queued", "running")

    row.locator(f'a[href="/runs/{run_id}"]').first.click()
    page.wait_for_url(f"**/runs/{run_id}")
    key = "critic/loss"
    card = page.locator(f'.chart-card[data-key="{key}"]')
    shown_at_open = card.count()
    # Points arrive over the stream while the page is open, until the job has ended.
    deadline = time.monotonic() + JOB_START_S
    while jobs_api.get(f"/api/jobs/{job['id']}").json()["state"] not in ("succeeded", "failed"):
        assert time.monotonic() < deadline, "the tiny job did not finish in time"
        time.sleep(0.5)
    assert jobs_api.get(f"/api/jobs/{job['id']}").json()["state"] == "succeeded"
    stored = jobs_api.get(f"/api/runs/{run_id}/metrics", params={"keys": key}).json()
    n = len(stored["series"][key]["step"])
    assert n >= 2
    page.wait_for_function(
        f"document.querySelector('.chart-card[data-key=\"{key}\"]')?.dataset.points === '{n}'",
        timeout=patient(5000),
    )
    assert shown_at_open == 0, "the job had logged before the page opened: nothing was live"
    # The log tail follows the job's log to its last line.
    log = page.locator(".log-card .log-tail")
    log.filter(has_text="succeeded at step 300").wait_for(timeout=5000)
    assert "step 300/300" in log.inner_text()

    page.goto(f"{jobs_api.base_url}/runs")
    cell = page.locator(f'tr[data-run-id="{run_id}"] td[data-col="progress"]')
    cell.filter(has_text="300/300").wait_for()
    assert page.locator(f'tr[data-run-id="{run_id}"] td[data-col="status"]').inner_text() == (
        "succeeded"
    )


def test_cancel_running_job_from_the_table(page, jobs_api: httpx.Client) -> None:
    config = {k: v for k, v in TINY.items() if k not in ("policy_hidden", "critic_hidden")}
    config = {k: int(v) for k, v in config.items()} | {"steps": 200_000}
    job = jobs_api.post("/api/jobs", json={"config": config}).json()
    page.goto(f"{jobs_api.base_url}/runs")
    row = page.locator(f'tr[data-run-id="{job["run_id"]}"]')
    page.wait_for_function(
        f"document.querySelector('tr[data-run-id=\"{job['run_id']}\"]')"
        "?.dataset.jobState === 'running'",
        timeout=JOB_START_S * 1000,
    )
    # The progress bar shows the job's steps out of its total.
    row.locator("td[data-col=progress]").filter(has_text="/200k").wait_for()

    # Dismissing the confirmation leaves the job alone.
    page.once("dialog", lambda d: d.dismiss())
    row.locator("button[name=cancel]").click()
    time.sleep(0.5)
    assert jobs_api.get(f"/api/jobs/{job['id']}").json()["state"] == "running"

    page.once("dialog", lambda d: d.accept())
    row.locator("button[name=cancel]").click()
    page.wait_for_function(
        f"document.querySelector('tr[data-run-id=\"{job['run_id']}\"]')"
        "?.dataset.jobState === 'cancelled'",
        timeout=patient(40_000),
    )
    assert jobs_api.get(f"/api/jobs/{job['id']}").json()["state"] == "cancelled"
    assert row.locator("td[data-col=status]").inner_text() == "cancelled"

    # Retry queues the same job again (it resumes its run); cancel it again through the API.
    row.locator("button[name=retry]").click()
    page.wait_for_function(
        f"['queued', 'running'].includes(document.querySelector('tr[data-run-id=\"{job['run_id']}\"]')"
        "?.dataset.jobState)",
        timeout=patient(10_000),
    )
    assert jobs_api.get(f"/api/jobs/{job['id']}").json()["attempts"] >= 1
    jobs_api.post(f"/api/jobs/{job['id']}/cancel")
