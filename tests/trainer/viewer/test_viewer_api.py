"""POST/GET/DELETE /api/viewers with real viewer child processes on the test run."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest
from support.patience import patient
from support.server import local_client

from backend.main import create_app
from backend.settings import Settings

pytestmark = [
    pytest.mark.slow,
    pytest.mark.timeout(240),
]  # trains the session's cheetah run; starts viewers


@pytest.fixture
def api(viewer_data, tmp_path: Path):
    settings = Settings(
        database_url=viewer_data.db_url, data_dir=viewer_data.data_dir,
        frontend_dist=tmp_path / "dist", executor="off", max_viewers=1, api_token=None,
    )  # fmt: skip
    with local_client(create_app(settings)) as client:
        yield client
        for v in client.get("/api/viewers").json()["data"]:
            client.delete(f"/api/viewers/{v['id']}")


def test_unknown_run_is_404_and_a_run_without_checkpoint_422(api, viewer_data):
    r = api.post("/api/viewers", json={"run_id": 9999, "mode": "live"})
    assert r.status_code == 404 and "9999" in r.json()["detail"]
    r = api.post("/api/viewers", json={"run_id": viewer_data.bare_run_id, "mode": "live"})
    assert r.status_code == 422, r.text
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "run_id"] and "no checkpoint" in err["msg"]
    r = api.post("/api/viewers", json={"run_id": viewer_data.run_id, "mode": "fly"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "mode"]
    assert api.get("/api/viewers").json()["count"] == 0


def test_start_list_limit_and_stop_a_viewer(api, viewer_data):
    r = api.post("/api/viewers", json={"run_id": viewer_data.run_id, "mode": "replay"})
    assert r.status_code == 201, r.text
    viewer = r.json()
    assert viewer["url"].startswith("http://127.0.0.1:") and viewer["ready"]
    page = httpx.get(viewer["url"], timeout=patient(10))
    assert page.status_code == 200 and "<html" in page.text.lower()
    assert httpx.get(viewer["state_url"], timeout=patient(10)).json()["mode"] == "replay"
    listed = api.get("/api/viewers").json()
    assert [v["id"] for v in listed["data"]] == [viewer["id"]]

    r = api.post("/api/viewers", json={"run_id": viewer_data.run_id, "mode": "live"})
    assert r.status_code == 429 and "ANYCOST_MAX_VIEWERS" in r.json()["detail"]

    assert api.delete(f"/api/viewers/{viewer['id']}").status_code == 204
    assert api.get("/api/viewers").json()["count"] == 0
    with pytest.raises(httpx.TransportError):
        httpx.get(viewer["state_url"], timeout=2)
    assert api.delete(f"/api/viewers/{viewer['id']}").status_code == 404
