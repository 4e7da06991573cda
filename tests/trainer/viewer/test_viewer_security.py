"""POST /api/viewers opens only the run's own files: `rollout` must name one of the run's
rollout-states artifacts (422 naming the field, the same answer whether or not a server file of
that name exists); the viewer gets the database URL by environment, never on its command line."""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path

import pytest
from sqlalchemy.engine import make_url
from support.server import local_client

from backend.main import create_app
from backend.settings import Settings

pytestmark = [pytest.mark.slow, pytest.mark.timeout(240)]  # trains the session's cheetah run


def _api(db_url: str, data_dir: Path, tmp_path: Path):
    settings = Settings(
        database_url=db_url, data_dir=data_dir, frontend_dist=tmp_path / "dist",
        executor="off", max_viewers=1, api_token=None,
    )  # fmt: skip
    return local_client(create_app(settings))


def test_rollout_must_be_one_of_the_runs_rollout_artifacts(viewer_data, tmp_path: Path) -> None:
    with _api(viewer_data.db_url, viewer_data.data_dir, tmp_path) as api:
        arts = api.get(f"/api/runs/{viewer_data.run_id}/artifacts").json()["data"]
        checkpoint = next(a for a in arts if a["kind"] == "checkpoint")
        outside = tmp_path / "exists.npz"
        outside.write_bytes(viewer_data.rollout_path.read_bytes())  # a valid rollout, elsewhere
        answers = {}
        for given in (str(outside), str(tmp_path / "missing.npz"), "/etc/passwd",
                      "../../anycost.db", checkpoint["path"], str(checkpoint["id"])):  # fmt: skip
            r = api.post("/api/viewers", json={"run_id": viewer_data.run_id, "mode": "replay",
                                               "rollout": given})  # fmt: skip
            assert r.status_code == 422, (given, r.text)
            (err,) = r.json()["detail"]
            assert err["loc"] == ["body", "rollout"] and "rollout-states artifact" in err["msg"]
            answers[given] = err["msg"].replace(repr(given), "<given>")
        assert len(set(answers.values())) == 1  # no "does this file exist" oracle
        assert api.get("/api/viewers").json()["count"] == 0  # nothing was started

        rollout = next(a for a in arts if a["kind"] == "rollout-states")
        r = api.post("/api/viewers", json={"run_id": viewer_data.run_id, "mode": "replay",
                                           "rollout": str(rollout["id"])})  # fmt: skip
        assert r.status_code == 201, r.text
        assert r.json()["rollout"] == rollout["path"]
        assert api.delete(f"/api/viewers/{r.json()['id']}").status_code == 204


def test_a_viewer_gets_the_database_url_by_environment(
    pg_url_with_password: str, tmp_path: Path, secret_in_cmdlines: Callable
) -> None:
    from storage.tracker import Tracker
    from trainer.config import TrainConfig
    from trainer.loop import Trainer

    data_dir = tmp_path / "data"
    cfg = TrainConfig(task="cartpole-swingup", policy_hidden=(8,), critic_hidden=(8,))
    tracker = Tracker.from_uri(pg_url_with_password, data_dir=data_dir)
    run_id = tracker.start_run(config=cfg.model_dump(mode="json"), task=cfg.task,
                               method=cfg.method)  # fmt: skip
    Trainer(cfg, tracker, out=io.StringIO()).checkpoint()
    tracker.close()
    with _api(pg_url_with_password, data_dir, tmp_path) as api:
        r = api.post("/api/viewers", json={"run_id": run_id, "mode": "live"})
        assert r.status_code == 201, r.text  # it read the run and its checkpoint from PostgreSQL
        viewer = r.json()
        with open(f"/proc/{viewer['pid']}/cmdline", "rb") as f:
            assert b"trainer.viewer" in f.read()
        assert secret_in_cmdlines(make_url(pg_url_with_password).password) == {}
        assert api.delete(f"/api/viewers/{viewer['id']}").status_code == 204


def test_a_viewer_over_http_sends_the_token(tmp_path: Path, monkeypatch) -> None:
    """With ANYCOST_AUTH=all (a token's default) the viewer's reads need the token too."""
    import httpx
    from support.server import CLIENT_HEADERS, ServerProcess

    from trainer.viewer.source import RunSource

    server = ServerProcess.start(tmp_path / "data", env={"ANYCOST_API_TOKEN": "v-t0k"}, timeout=30)
    try:
        good = {**CLIENT_HEADERS, "Authorization": "Bearer v-t0k"}
        rid = httpx.post(f"{server.url}/api/runs", json={"task": "cartpole-swingup"},
                         headers=good).json()["id"]  # fmt: skip
        monkeypatch.setenv("ANYCOST_API_TOKEN", "v-t0k")
        source = RunSource(server.url, tmp_path, rid)
        assert source.run.id == rid and source.run.task == "cartpole-swingup"
        source.close()
    finally:
        server.stop()
