"""The MuJoCo → viser conversion: a node per visible geom, colours from the model, and poses
that follow MjData (in-process viser server, no browser). The meshes themselves are
trainer/scene's (tests/trainer/scene/test_scene_meshes.py)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import viser
from support.mjcf import every_geom, geom_id
from support.server import free_port

from trainer.scene.model import geom_rgba, visible_geoms
from trainer.viewer.scene import MujocoScene

pytestmark = pytest.mark.slow  # a viser server


def test_scene_has_a_node_per_visible_geom_posed_from_mjdata():
    model = every_geom()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geoms = visible_geoms(model)
    hidden = geom_id(model, "hidden")
    assert hidden not in geoms and len(geoms) == model.ngeom - 1
    floor = geom_id(model, "floor")
    np.testing.assert_allclose(geom_rgba(model, floor), [0, 0, 1, 1])  # from the material
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        scene = MujocoScene(server, model, data)
        assert len(scene.handles) == len(geoms)
        data.qvel[:3] = [1.0, 0.5, 2.0]
        data.qvel[3:6] = [0.3, 0.0, 1.0]
        for _ in range(50):
            mujoco.mj_step(model, data)
        scene.update(data)
        poses = scene.poses()
        for g, name in zip(geoms, scene.names, strict=True):
            np.testing.assert_allclose(poses[name][:3], data.geom_xpos[g], atol=1e-6)
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, data.geom_xmat[g])
            # q and −q are the same rotation
            assert abs(abs(np.dot(poses[name][3:], quat)) - 1) < 1e-6
    finally:
        server.stop()
