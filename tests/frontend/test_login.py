"""The dashboard on a server with ANYCOST_API_TOKEN set, in real Chromium: a page asks for the
token once, then every view works — reads, the live stream, and writes such as launching a job —
until the user signs out; a wrong token is said so."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from dashhelpers import _ensure_built
from support.patience import patient
from support.server import CLIENT_HEADERS, ServerProcess

pytestmark = [
    pytest.mark.slow,  # a server, Chromium and a trainer job
    pytest.mark.timeout(180),
    pytest.mark.allow_console("status of 401"),  # what a signed-out page's requests get
]

TOKEN = "lab-t0ken-for-the-browser"
BEARER = {**CLIENT_HEADERS, "Authorization": f"Bearer {TOKEN}"}


@pytest.fixture
def guarded(tmp_path: Path) -> Iterator[tuple[str, httpx.Client]]:
    _ensure_built()
    server = ServerProcess.start(tmp_path / "data", env={"ANYCOST_API_TOKEN": TOKEN})
    try:
        with httpx.Client(base_url=server.url, headers=BEARER, timeout=patient(10)) as api:
            yield server.url, api
    finally:
        server.stop()


def test_sign_in_once_then_read_stream_and_launch_until_signing_out(page, guarded) -> None:
    url, api = guarded
    run = api.post("/api/runs", json={"name": "before-sign-in"}).json()

    page.goto(f"{url}/runs")
    page.wait_for_url("**/login?next=%2Fruns")  # a first visit: asked, not "signed out"
    assert "needs its API token" in page.locator(".login-reason").inner_text()
    page.fill("input[name=token]", "a guess")
    page.click("button[name=sign-in]")
    page.locator(".login-error", has_text="Wrong token.").wait_for()

    page.fill("input[name=token]", TOKEN)
    page.click("button[name=sign-in]")
    page.wait_for_url(f"{url}/runs")
    page.locator(f'.runs-table tr[data-run-id="{run["id"]}"]').wait_for()
    page.locator("#live.live-live").wait_for()  # the stream, by the cookie alone
    assert TOKEN not in page.evaluate("document.cookie + JSON.stringify(localStorage)")

    # a write from the UI: launch a job (it failed with 401 before sign-in existed)
    page.goto(f"{url}/launch")
    page.locator("details[data-group=advanced] > summary").click()
    for name, value in {"steps": "300", "learning_starts": "100", "batch_size": "8"}.items():
        page.fill(f"form.launch-form [name={name}]", value)
    page.click("button[name=launch]")
    page.wait_for_url("**/runs?new=*")
    run_id = int(page.url.rsplit("=", 1)[1])
    (job,) = api.get("/api/jobs", params={"run_id": run_id}).json()["data"]
    api.post(f"/api/jobs/{job['id']}/cancel")

    page.click("button[name=sign-out]")
    page.wait_for_url("**/login?signed_out=1&**")
    assert "Signed out" in page.locator(".login-reason").inner_text()
    assert page.evaluate("fetch('/api/runs').then(r => r.status)") == 401
