"""The MuJoCo → viser conversion: every geom type against the model's sizes and colours, and
poses that follow MjData (in-process viser server, no browser)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import viser
from support.server import free_port

from trainer.viewer import geometry
from trainer.viewer.scene import MujocoScene, geom_rgba, visible_geoms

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


def _extent(mesh):
    v, f = mesh
    assert f.max() < len(v) and f.min() >= 0
    return v.min(0), v.max(0)


def test_capsule_cylinder_ellipsoid_span_their_sizes():
    lo, hi = _extent(geometry.capsule(0.05, 0.2))
    np.testing.assert_allclose(lo, [-0.05, -0.05, -0.25], atol=2e-3)
    np.testing.assert_allclose(hi, [0.05, 0.05, 0.25], atol=2e-3)
    lo, hi = _extent(geometry.cylinder(0.05, 0.2))
    np.testing.assert_allclose(hi, [0.05, 0.05, 0.2], atol=2e-3)
    lo, hi = _extent(geometry.ellipsoid(np.array([0.1, 0.2, 0.3])))
    np.testing.assert_allclose(hi, [0.1, 0.2, 0.3], atol=2e-3)
    np.testing.assert_allclose(lo, [-0.1, -0.2, -0.3], atol=2e-3)


def test_closed_meshes_face_outwards():
    # For a closed surface with outward faces the signed volume (divergence theorem) is > 0
    # and equals the solid's volume.
    def volume(mesh):
        v, f = mesh
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)

    r, h = 0.05, 0.2
    assert volume(geometry.cylinder(r, h, 64)) == pytest.approx(np.pi * r * r * 2 * h, rel=0.01)
    assert volume(geometry.capsule(r, h, 64, 16)) == pytest.approx(
        np.pi * r * r * 2 * h + 4 / 3 * np.pi * r**3, rel=0.01
    )
    axes = np.array([0.1, 0.2, 0.3])
    assert volume(geometry.ellipsoid(axes, 64, 32)) == pytest.approx(
        4 / 3 * np.pi * axes.prod(), rel=0.01
    )


def test_plane_and_heightfield_follow_mujoco_conventions():
    lo, hi = _extent(geometry.plane(0, 0))
    assert hi[0] == geometry.PLANE_EXTENT and lo[2] == hi[2] == 0
    model = mujoco.MjModel.from_xml_string(XML)
    v, _ = geometry.model_heightfield(model, 0)
    lo, hi = v.min(0), v.max(0)
    np.testing.assert_allclose([lo[0], hi[0], lo[1], hi[1]], [-1.5, 1.5, -1, 1], atol=1e-6)
    assert hi[2] == pytest.approx(0.3) and lo[2] == pytest.approx(-0.1)  # elev_z, base_z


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
