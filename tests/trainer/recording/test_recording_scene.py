"""The MuJoCo → Rerun geom converter, one test per geom type, against the model's own sizes."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import rerun as rr

from trainer.recording import scene

# Every geom type, with sizes that differ per axis so a swapped axis shows; the plane has an
# infinite side, no material (untextured) and a non-default colour.
MJCF = """
<mujoco>
  <asset>
    <mesh name="tet" vertex="0 0 0  0.3 0 0  0 0.2 0  0 0 0.1"/>
    <hfield name="hill" nrow="3" ncol="4" size="2 1 0.5 0.1"
            elevation="0 1 2 3  1 2 3 4  0 0 0 1"/>
    <material name="red" rgba="1 0 0 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 3 0.1" rgba="0.2 0.3 0.4 1"/>
    <geom name="terrain" type="hfield" hfield="hill" pos="5 0 0"/>
    <body name="b" pos="0 0 1" quat="0.7071068 0 0 0.7071068">
      <freejoint/>
      <geom name="box" type="box" size="0.1 0.2 0.3" material="red"/>
      <geom name="sphere" type="sphere" size="0.15" pos="0 0 0.5"/>
      <geom name="ellipsoid" type="ellipsoid" size="0.1 0.2 0.3" pos="0 0 1"/>
      <geom name="capsule" type="capsule" size="0.05 0.25" pos="0.5 0 0"/>
      <geom name="cylinder" type="cylinder" size="0.07 0.4" pos="-0.5 0 0"/>
      <geom name="mesh" type="mesh" mesh="tet" pos="0 0.5 0"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(MJCF)


def _geom(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)


def _values(arch: rr.AsComponents, component: str) -> np.ndarray:
    """One component of an archetype as a numpy array (e.g. "half_sizes")."""
    return np.asarray(getattr(arch, component).as_arrow_array().to_pylist(), dtype=np.float64)


def _packed(rgba: np.ndarray) -> int:
    """0xRRGGBBAA of a MuJoCo float rgba, as Rerun stores colours."""
    r, g, b, a = (int(round(float(c) * 255)) for c in rgba)
    return (r << 24) | (g << 16) | (b << 8) | a


def test_box_half_sizes_and_material_colour(model):
    g = _geom(model, "box")
    arch = scene.geom_archetype(model, g)
    assert isinstance(arch, rr.Boxes3D)
    np.testing.assert_allclose(_values(arch, "half_sizes")[0], model.geom_size[g], rtol=1e-6)
    # default geom rgba → the material's red
    mat = model.geom_matid[g]
    assert arch.colors.as_arrow_array().to_pylist()[0] == _packed(model.mat_rgba[mat]) == 0xFF0000FF


@pytest.mark.parametrize("name", ["sphere", "ellipsoid"])
def test_sphere_and_ellipsoid_half_sizes(model, name):
    g = _geom(model, name)
    arch = scene.geom_archetype(model, g)
    assert isinstance(arch, rr.Ellipsoids3D)
    size = model.geom_size[g]
    expected = [size[0]] * 3 if name == "sphere" else size
    np.testing.assert_allclose(_values(arch, "half_sizes")[0], expected, rtol=1e-6)


def test_capsule_is_centred_like_mujoco(model):
    g = _geom(model, "capsule")
    arch = scene.geom_archetype(model, g)
    r, h = model.geom_size[g, :2]
    assert isinstance(arch, rr.Capsules3D)
    np.testing.assert_allclose(_values(arch, "lengths"), [2 * h], rtol=1e-6)
    np.testing.assert_allclose(_values(arch, "radii"), [r], rtol=1e-6)
    # Rerun's capsule runs from its origin to +z: shifted by −h it spans [−h, h] like MuJoCo's
    np.testing.assert_allclose(_values(arch, "translations")[0], [0, 0, -h], rtol=1e-6)


def test_cylinder_length_and_radius(model):
    g = _geom(model, "cylinder")
    arch = scene.geom_archetype(model, g)
    r, h = model.geom_size[g, :2]
    assert isinstance(arch, rr.Cylinders3D)
    np.testing.assert_allclose(_values(arch, "lengths"), [2 * h], rtol=1e-6)
    np.testing.assert_allclose(_values(arch, "radii"), [r], rtol=1e-6)


def test_untextured_infinite_plane_is_drawn_finite(model):
    g = _geom(model, "floor")
    arch = scene.geom_archetype(model, g)
    assert isinstance(arch, rr.Mesh3D)
    v = _values(arch, "vertex_positions")
    assert v[:, 1].max() == pytest.approx(model.geom_size[g, 1])  # finite side: its size
    assert v[:, 0].max() >= 10.0  # infinite side (size 0): spans the scene
    assert np.all(v[:, 2] == 0)
    assert arch.albedo_factor.as_arrow_array().to_pylist()[0] == _packed(model.geom_rgba[g])


def test_mesh_vertices_and_faces_come_from_the_model(model):
    g = _geom(model, "mesh")
    arch = scene.geom_archetype(model, g)
    m = model.geom_dataid[g]
    assert isinstance(arch, rr.Mesh3D)
    v = _values(arch, "vertex_positions")
    tris = _values(arch, "triangle_indices").astype(int)
    assert len(v) == model.mesh_vertnum[m] and len(tris) == model.mesh_facenum[m] == 4
    assert tris.max() == len(v) - 1
    # MuJoCo moves the vertices into the mesh's inertial frame and the geom pose compensates:
    # pose ∘ vertices must give back the XML's vertices at the XML's position in the body
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[g])
    in_body = v @ rot.reshape(3, 3).T + model.geom_pos[g]
    xml = np.array([[0, 0, 0], [0.3, 0, 0], [0, 0.2, 0], [0, 0, 0.1]]) + [0, 0.5, 0]
    np.testing.assert_allclose(np.sort(in_body, 0), np.sort(xml, 0), atol=1e-5)


def test_hfield_grid_spans_its_size_and_elevation(model):
    g = _geom(model, "terrain")
    arch = scene.geom_archetype(model, g)
    h = model.geom_dataid[g]
    rx, ry, elev, _ = model.hfield_size[h]
    nrow, ncol = model.hfield_nrow[h], model.hfield_ncol[h]
    v = _values(arch, "vertex_positions")
    tris = _values(arch, "triangle_indices")
    assert len(v) == nrow * ncol and len(tris) == 2 * (nrow - 1) * (ncol - 1)
    np.testing.assert_allclose([v[:, 0].min(), v[:, 0].max()], [-rx, rx], rtol=1e-6)
    np.testing.assert_allclose([v[:, 1].min(), v[:, 1].max()], [-ry, ry], rtol=1e-6)
    # MuJoCo normalises the data to [0, 1]; the top of the field is at the elevation
    assert v[:, 2].max() == pytest.approx(elev) and v[:, 2].min() == pytest.approx(0)
    # row 0 lies at −y: its highest point is the last column (value 3 of 0..4)
    row0 = v[:ncol]
    assert np.all(row0[:, 1] == pytest.approx(-ry)) and row0[:, 2].argmax() == ncol - 1


def test_quaternions_are_converted_to_xyzw(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "b")
    w, x, y, z = data.xquat[b]
    np.testing.assert_allclose(scene.xyzw(data.xquat[b]), [x, y, z, w])
    assert z == pytest.approx(np.sqrt(0.5), abs=1e-6)  # 90° about z, as written in the XML


def test_every_geom_of_the_model_gets_an_entity(model, tmp_path):
    rec = rr.RecordingStream("anycost-test", recording_id="scene")
    rec.save(tmp_path / "scene.rrd")
    paths = scene.log_scene(rec, model)
    rec.flush()
    assert len(set(paths)) == model.ngeom
