"""The two modes without a browser, on a non-conditional run: live simply runs the policy,
and replay of a run with no recorded rollout records one from the checkpoint first."""

from __future__ import annotations

import io
import socket
from pathlib import Path

import numpy as np
import pytest
import viser
from support.patience import patient

from storage.tracker import Tracker
from trainer.config import TrainConfig
from trainer.loop import Trainer
from trainer.scene.rollout import load_rollout, save_rollout
from trainer.viewer.live import LiveViewer
from trainer.viewer.policy import ViewerPolicy
from trainer.viewer.record import record_rollout

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]  # trains a run and serves viser


@pytest.fixture(scope="module")
def cartpole(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, Path]:
    """(data dir, run id, checkpoint) of an untrained cartpole run: loop.py's own checkpoint."""
    d = tmp_path_factory.mktemp("cartpole")
    cfg = TrainConfig(task="cartpole-swingup", policy_hidden=(16, 16), critic_hidden=(16, 16))
    tracker = Tracker.from_uri(f"sqlite:///{d / 'anycost.db'}", data_dir=d)
    run_id = tracker.start_run(config=cfg.model_dump(mode="json"), task=cfg.task)
    path = Trainer(cfg, tracker, out=io.StringIO()).checkpoint()
    tracker.close()
    return d, run_id, d / "runs" / str(run_id) / path


def _server() -> viser.ViserServer:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return viser.ViserServer(host="127.0.0.1", port=port, verbose=False)


def test_live_runs_a_non_conditional_policy_at_real_time(cartpole):
    _, _, ckpt = cartpole
    policy = ViewerPolicy(ckpt)
    assert not policy.conditional
    server = _server()
    try:
        viewer = LiveViewer(server, policy)
        assert viewer.slider is None  # nothing to steer
        q0 = viewer.state()["qpos"]
        viewer.tick(0.2)  # 0.2 s of wall clock = 20 policy steps of 10 ms
        state = viewer.state()
        assert state["sim_steps"] == 20 and state["observed_z"] is None
        assert state["sim_time"] == pytest.approx(0.2)
        assert state["qpos"] != q0
        assert state["lambda"] is not None and state["lambda"] > 0  # constrained: λ(s_t)
        viewer._press("reset")
        viewer.tick(0.01)
        assert viewer.state()["episodes"] == 1 and viewer.state()["sim_time"] < 0.05
    finally:
        server.stop()


def test_rollout_round_trip_matches_the_episode(cartpole, tmp_path):
    _, _, ckpt = cartpole
    rollout = record_rollout(ViewerPolicy(ckpt), 25)
    save_rollout(tmp_path / "r.npz", rollout)
    back = load_rollout(tmp_path / "r.npz")
    assert len(back) == 26 and back.task == "cartpole-swingup"  # reset state + 25 steps
    np.testing.assert_allclose(back.qpos, rollout.qpos)
    assert np.all(np.diff(back.time) > 0) and back.series["reward"][0] == 0.0
    assert np.isnan(back.series["goal"]).all()  # not conditional
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not an .npz"):
        load_rollout(tmp_path / "bad.npz")


def test_replay_without_a_recorded_rollout_records_one(cartpole, start_viewer_at):
    d, run_id, _ = cartpole
    viewer, log = start_viewer_at(
        d, "--run", str(run_id), "--mode", "replay", "--record-steps", "30"
    )
    assert "no recorded rollout: recording one" in log()
    state = viewer.state()
    assert state["mode"] == "replay" and state["steps"] == 31 and state["step"] == 0


def test_a_viewer_without_a_browser_stops_itself(cartpole, start_viewer_at):
    d, run_id, _ = cartpole
    viewer, log = start_viewer_at(d, "--run", str(run_id), "--mode", "live", "--idle-timeout", "2")
    assert viewer.proc.wait(timeout=patient(60)) == 0
    assert "no browser for 2 s: stopping" in log()
