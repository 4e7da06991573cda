"""The bundled Rerun web viewer in headless Chromium: it loads from the backend, opens a
recorded rollout from the backend, stays offline, and logs no console error; the dashboard's
run page links to it and shows the λ heatmaps with a slider."""

from __future__ import annotations

import pytest
from support import patience
from support.recorded import BrowserPage, RecordedRun, in_browser
from support.server import ServerProcess

pytestmark = pytest.mark.slow  # `anycost serve` and Chromium


def _listing(recording_server: ServerProcess, run_id: int) -> dict:
    return patience.get(f"{recording_server.url}/api/rerun/runs/{run_id}/recordings").json()


def test_viewer_opens_a_recording_from_the_backend(
    recorded: RecordedRun, recording_server: ServerProcess
):
    rollout = next(
        r
        for r in _listing(recording_server, recorded.run_id)["recordings"]
        if r["kind"] == "rerun-rollout"
    )

    def check(b: BrowserPage) -> None:
        pg = b.page
        with pg.expect_response(
            lambda r: r.url == rollout["url"], timeout=patience.patient(120_000)
        ) as resp:
            pg.goto(rollout["viewer_url"], wait_until="load", timeout=patience.patient(120_000))
        assert resp.value.status == 200
        pg.wait_for_selector("#the_canvas_id.visible", timeout=patience.patient(60_000))
        pg.wait_for_timeout(4000)  # let it decode and draw the recording
        assert "crashed" not in (pg.text_content("#center_text") or "")
        assert not b.errors, f"console errors: {b.errors}"
        # the viewer stays on the backend: no fonts, telemetry or update checks elsewhere
        outside = [u for u in b.urls if not u.startswith(recording_server.url)]
        assert not outside, outside

    in_browser(check)


def test_run_page_opens_rerun_and_slides_through_heatmaps(
    recorded: RecordedRun, recording_server: ServerProcess
):
    body = _listing(recording_server, recorded.run_id)

    def check(b: BrowserPage) -> None:
        pg = b.page
        pg.goto(f"{recording_server.url}/runs/{recorded.run_id}")
        card = pg.locator("[data-card=rerun]")
        links = card.locator("a[data-open=rerun]")
        links.first.wait_for(timeout=15_000)
        assert links.count() == len(body["recordings"])
        assert links.first.get_attribute("href") == body["recordings"][0]["viewer_url"]
        assert (
            card.locator("a[data-open=pareto]").get_attribute("href") == body["pareto_viewer_url"]
        )
        slider = card.locator("input[name=heatmap-step]")
        assert slider.get_attribute("max") == str(len(body["heatmaps"]) - 1)
        img = card.locator("img.heatmap-img")
        assert img.get_attribute("src") == body["heatmaps"][-1]["url"]  # the latest first
        slider.fill("0")
        assert img.get_attribute("src") == body["heatmaps"][0]["url"]
        step = card.locator("[data-heatmap-step]").get_attribute("data-heatmap-step")
        assert step == str(body["heatmaps"][0]["step"])
        # the image itself loads (a broken link would show as naturalWidth 0)
        pg.wait_for_function("() => document.querySelector('img.heatmap-img').naturalWidth > 0")
        assert not b.errors, f"console errors: {b.errors}"

    in_browser(check)
