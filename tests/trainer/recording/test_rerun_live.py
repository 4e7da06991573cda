"""Live streaming (opt-in): a recording trainer serves its training recording on a loopback
gRPC proxy, and the run's recordings listing shows the URL while the run is running."""

from __future__ import annotations

import io
import re
import socket

import pytest
from support import patience
from support.recorded import FAST
from support.server import ServerProcess

from storage.tracker import Tracker
from trainer.config import TrainConfig
from trainer.loop import Trainer

pytestmark = pytest.mark.slow  # a recording trainer and `anycost serve`


def _accepts(host: str, port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(1)
        return s.connect_ex((host, port)) == 0


def test_live_stream_url_is_loopback_and_listed_while_running(
    recording_server: ServerProcess, tmp_path, monkeypatch
):
    monkeypatch.setenv("ANYCOST_RERUN_LIVE", "1")
    cfg = TrainConfig(**FAST)
    tracker = Tracker.from_uri(recording_server.url, data_dir=tmp_path)
    tracker.start_run(config=cfg.model_dump(mode="json"), task=cfg.task, method=cfg.method)
    trainer = Trainer(cfg, tracker, out=io.StringIO())
    rec = trainer.recorder
    try:
        m = re.fullmatch(r"rerun\+http://127\.0\.0\.1:(\d+)/proxy", rec.live_url or "")
        assert m, rec.live_url
        port = int(m.group(1))
        assert _accepts("127.0.0.1", port)
        # bound to 127.0.0.1 only: another loopback address (reached if bound to all) is refused
        assert not _accepts("127.0.0.2", port)
        body = patience.get(
            f"{recording_server.url}/api/rerun/runs/{tracker.run_id}/recordings"
        ).json()
        assert body["live_url"] == rec.live_url
        assert body["live_viewer_url"].endswith(
            "url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A" + str(port) + "%2Fproxy"
        )
    finally:
        rec.close()
        tracker.set_status("cancelled")
        tracker.close()
    body = patience.get(f"{recording_server.url}/api/rerun/runs/{tracker.run_id}/recordings").json()
    assert body["live_url"] is None  # not running any more
