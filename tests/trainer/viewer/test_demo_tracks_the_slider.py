"""The committed demo policy (results/demo/, a conditional constrained cheetah) follows the live
viewer's target: set z to two values inside its training range and the velocity the viewer
reports, averaged over its 5 s window, comes within TOLERANCE of each; the λ(s, z) panel moves
with z. Headless: the viewer runs in this process and is read through `state()`, what its
/state endpoint serves."""

from __future__ import annotations

import socket

import pytest
import viser

from backend.cli.demo import DEMO_BUNDLE
from storage.run_bundle import read_bundle
from trainer.viewer.live import LiveViewer
from trainer.viewer.policy import ViewerPolicy

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]  # 16 s of cheetah at 100 steps/s

TOLERANCE = 0.15
"""m/s, the issue's figure"""
TARGETS = (1.0, 1.3)
"""m/s, inside the demo's training range 0.5–2. Where it tracks: measured this way (policy mean,
5 s after 3 s from a standstill) it reached 0.92 / 1.23 / 1.37 / 1.54 / 1.64 m/s at z = 1.0 /
1.3 / 1.5 / 1.7 / 2.0 and stood still at 0.7 (results/demo/README.md): 100k steps of training
learned the middle of the range."""
SETTLE_S = 3.0  # from the reset's standstill, before the 5 s window that is judged


def _demo_checkpoint():
    bundle = read_bundle(DEMO_BUNDLE)
    (ckpt,) = [a for a in bundle.artifacts if a["kind"] == "checkpoint"]
    return bundle, bundle.file(ckpt["path"])


def _run_for(viewer: LiveViewer, seconds: float) -> None:
    for _ in range(round(seconds / 0.25)):
        viewer.tick(0.25)  # tick() catches up at most 0.25 s per call


def test_the_demo_policy_follows_two_targets_and_lambda_moves_with_z():
    bundle, path = _demo_checkpoint()
    policy = ViewerPolicy(path)
    assert policy.conditional and policy.cfg.method == "constrained"
    lo, hi = policy.cfg.target_range
    assert lo <= min(TARGETS) and max(TARGETS) <= hi
    targets = TARGETS
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    try:
        viewer = LiveViewer(server, policy)
        seen = []
        for i, z in enumerate(targets):
            # An episode is 10 s: each target gets one of its own, as the Reset button starts.
            viewer._press("reset")
            viewer.set_target(z)
            _run_for(viewer, SETTLE_S)
            _run_for(viewer, viewer.state()["window_s"])
            state = viewer.state()
            assert state["observed_z"] == pytest.approx(z) and state["episodes"] == i + 1
            seen.append(state)
        for z, state in zip(targets, seen, strict=True):
            assert state["measured_mean"] == pytest.approx(z, abs=TOLERANCE), (z, state)
        # the panel's marker sits at the current (velocity, z): its row follows z
        assert seen[0]["heatmap"]["marker"][0] != seen[1]["heatmap"]["marker"][0]
        assert seen[0]["heatmap"]["lambda_mean"] != seen[1]["heatmap"]["lambda_mean"]
    finally:
        server.stop()
    assert bundle.run["method"] == "constrained"
