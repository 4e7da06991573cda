"""The viewer as a user sees it: a real viewer process, headless Chromium connected to it.

Replay: the browser's scene holds one node per geom, and moving the step slider poses the
bodies as MuJoCo does for that step of the recorded rollout. Live: moving the target slider
changes the z the policy observes (read back from the viewer's /state) and the simulation
(and the browser's scene) keeps advancing.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from viewer_helpers import geom_positions, open_viewer, scene_nodes

from trainer.scene.model import visible_geoms
from trainer.scene.rollout import load_rollout
from trainer.tasks import make_env
from trainer.viewer.scene import node_name

pytestmark = [pytest.mark.slow, pytest.mark.timeout(240)]  # viewer processes and Chromium


def _model():
    physics = make_env("cheetah-velocity").physics
    return physics.model.ptr, physics.data.ptr


def _wait(predicate, timeout: float = 20.0, what: str = "condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def test_replay_scene_has_every_geom_and_the_slider_poses_that_step(
    viewer_data, start_viewer, page
):
    model, data = _model()
    names = [node_name(model, g) for g in visible_geoms(model)]
    assert len(names) == model.ngeom  # cheetah: every geom is visible
    viewer = start_viewer("--run", str(viewer_data.run_id), "--mode", "replay")
    nodes = open_viewer(page, viewer.url, len(names))
    assert sorted(nodes) == sorted(names)

    rollout = load_rollout(viewer_data.rollout_path)
    torso = names.index(next(n for n in names if n.endswith("_torso")))
    start = geom_positions(model, data, rollout.qpos[0])
    np.testing.assert_allclose(nodes[names[torso]], start[torso], atol=1e-4)

    page.get_by_role("slider").first.focus()
    page.keyboard.press("End")  # the last step of the episode
    last = len(rollout) - 1
    _wait(lambda: viewer.state()["step"] == last, what="the viewer to show the last step")
    expected = geom_positions(model, data, rollout.qpos[last])
    assert np.abs(expected - start).max() > 1e-3  # the bodies did move over the episode

    def posed():
        got = scene_nodes(page)
        return all(np.allclose(got[n], expected[i], atol=1e-4) for i, n in enumerate(names))

    _wait(posed, what="the browser's bodies to take the poses of the last step")
    for _ in range(3):
        page.keyboard.press("ArrowLeft")
    _wait(lambda: viewer.state()["step"] == last - 3, what="three single steps back")
    state = viewer.state()
    assert state["values"]["reward"] == pytest.approx(rollout.series["reward"][last - 3])
    assert state["values"]["lambda"] == pytest.approx(rollout.series["lambda"][last - 3])

    # Play from the start at 0.25× (the 80-step episode then lasts 3.2 s), then pause: the timeline advances by itself meanwhile.
    page.get_by_role("slider").first.focus()
    page.keyboard.press("Home")
    _wait(lambda: viewer.state()["step"] == 0, what="the first step")
    page.get_by_role("button", name="0.25x").click()
    page.get_by_role("button", name="Play").click()
    _wait(lambda: (s := viewer.state())["playing"] and s["step"] > 5, what="playback")
    assert viewer.state()["speed"] == 0.25
    page.get_by_role("button", name="Pause").click()
    paused = _wait(lambda: not (s := viewer.state())["playing"] and s, what="pause")
    time.sleep(0.5)
    assert viewer.state()["step"] == paused["step"]


def test_live_slider_sets_the_observed_target_and_the_simulation_advances(
    viewer_data, start_viewer, page
):
    model, _ = _model()
    viewer = start_viewer("--run", str(viewer_data.run_id), "--mode", "live")
    nodes = open_viewer(page, viewer.url, model.ngeom)
    torso = next(n for n in nodes if n.endswith("_torso"))
    before = viewer.state()
    assert before["conditional"] and 0.0 <= before["observed_z"] <= 1.0

    page.get_by_role("slider").first.focus()
    page.keyboard.press("End")  # the slider's maximum: beyond the training range [0, 1]
    state = _wait(
        lambda: (s := viewer.state())["observed_z"] is not None and s["observed_z"] > 1.0 and s,
        what="the policy to observe the new target",
    )
    assert state["target"] == pytest.approx(state["observed_z"])
    assert state["goal"] == [pytest.approx(state["observed_z"])]
    _wait(lambda: "outside the training range" in page.content(), what="the out-of-range mark")

    # The simulation keeps running at about real time, and the browser sees it move.
    t0, p0 = viewer.state()["sim_time"], scene_nodes(page)[torso]
    time.sleep(1.5)
    later = viewer.state()
    assert later["sim_steps"] > before["sim_steps"]
    assert later["sim_time"] - t0 > 0.5 or later["episodes"] > state["episodes"]
    _wait(lambda: not np.allclose(scene_nodes(page)[torso], p0, atol=1e-5), what="motion")
    assert later["lambda"] is not None and later["lambda"] > 0  # λ(s_t, z) from the critic
    assert later["eval_points"] >= 1  # the run's evaluations in the Pareto panel
