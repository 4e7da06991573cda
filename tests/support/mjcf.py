"""A small MuJoCo model with every geom type the viewers draw, for the tests of trainer/scene and
of both viewers: box, sphere, capsule, cylinder, ellipsoid and mesh on a free body; an infinite
plane coloured by its material, a heightfield, and a geom in a group MuJoCo's viewer hides.
"""

from __future__ import annotations

import mujoco

_XML = """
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
    {extra}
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


def every_geom(extra: str = "") -> mujoco.MjModel:
    """The model, with `extra` (MJCF elements) added to the world body."""
    return mujoco.MjModel.from_xml_string(_XML.format(extra=extra))


def geom_id(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
