"""The MuJoCo → viser conversion: a node per visible geom, colours from the model, and poses
that follow MjData (in-process viser server, no browser). The meshes themselves are
trainer/scene's (tests/trainer/scene/test_scene_meshes.py)."""

from __future__ import annotations

import mujoco
import numpy as np
import viser
from support.server import free_port

from trainer.scene.model import geom_rgba, visible_geoms
from trainer.viewer.scene import MujocoScene

XML = """
<mujoco>
  <asset>
    <hfield name="terrain" nrow="4" ncol="5" size="1.5 1 0.3 0.1"
            elevation="0 0 0 0 0  0 .5 1 .5 0  0 .5 1 .5 0  0 0 0 0 0"/>
    <mesh name="tetra" vertex="0 0 0  1 0 0  0 1 0  0 0 1"/>
    <material name="blue" rgba="0 0 1 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" material="blue"/>
    <geom name="ground" type="hfield" hfield="terrain" pos="4 0 0"/>
    <geom name="hidden" type="sphere" size=".1" group="4"/>
    <body name="b" pos="0 0 1">
      <freejoint/>
      <geom name="box" type="box" size=".1 .2 .3" rgba="1 0 0 1"/>
      <geom name="ball" type="sphere" size=".1" pos="0 0 .5"/>
      <geom name="pill" type="capsule" size=".05 .2" pos=".5 0 0" rgba="0 1 0 .5"/>
      <geom name="can" type="cylinder" size=".05 .2" pos="-.5 0 0"/>
      <geom name="egg" type="ellipsoid" size=".1 .2 .3" pos="0 .5 0"/>
      <geom name="tet" type="mesh" mesh="tetra" pos="0 -.5 0"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_scene_has_a_node_per_visible_geom_posed_from_mjdata():
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geoms = visible_geoms(model)
    hidden = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "hidden")
    assert hidden not in geoms and len(geoms) == model.ngeom - 1
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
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
