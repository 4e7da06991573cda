"""The geometry both viewers draw (trainer/scene/model.py, meshes.py): meshes span the geom
sizes MuJoCo gives, close and face outwards; planes and heightfields follow MuJoCo's
conventions, and the Rerun recorder's heightfield is the top of the viser viewer's solid."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from support.mjcf import every_geom, geom_id

from trainer.scene import meshes
from trainer.scene.model import (
    PLANE_EXTENT,
    geom_rgba,
    hfield,
    mesh_arrays,
    plane_half_extents,
    visible_geoms,
)

# Beside the shared model: a plane infinite along y only, and a geom drawn fully transparent.
EXTRA = """
    <geom name="wall" type="plane" size="2 0 1" pos="0 5 0"/>
    <geom name="clear" type="sphere" size=".1" rgba="1 1 1 0"/>
"""


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return every_geom(EXTRA)


def _extent(mesh):
    v, f = mesh
    assert f.max() < len(v) and f.min() >= 0
    return v.min(0), v.max(0)


def test_capsule_cylinder_ellipsoid_span_their_sizes():
    lo, hi = _extent(meshes.capsule(0.05, 0.2))
    np.testing.assert_allclose(lo, [-0.05, -0.05, -0.25], atol=2e-3)
    np.testing.assert_allclose(hi, [0.05, 0.05, 0.25], atol=2e-3)
    lo, hi = _extent(meshes.cylinder(0.05, 0.2))
    np.testing.assert_allclose(hi, [0.05, 0.05, 0.2], atol=2e-3)
    lo, hi = _extent(meshes.ellipsoid(np.array([0.1, 0.2, 0.3])))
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
    assert volume(meshes.cylinder(r, h, 64)) == pytest.approx(np.pi * r * r * 2 * h, rel=0.01)
    assert volume(meshes.capsule(r, h, 64, 16)) == pytest.approx(
        np.pi * r * r * 2 * h + 4 / 3 * np.pi * r**3, rel=0.01
    )
    axes = np.array([0.1, 0.2, 0.3])
    assert volume(meshes.ellipsoid(axes, 64, 32)) == pytest.approx(
        4 / 3 * np.pi * axes.prod(), rel=0.01
    )


def test_plane_and_heightfield_follow_mujoco_conventions(model):
    assert 2 * model.stat.extent < PLANE_EXTENT  # a small model: the least extent applies
    hx, hy = plane_half_extents(model, geom_id(model, "floor"))  # size 0 0: infinite both ways
    assert (hx, hy) == (PLANE_EXTENT, PLANE_EXTENT)
    assert plane_half_extents(model, geom_id(model, "wall")) == (2.0, PLANE_EXTENT)
    lo, hi = _extent(meshes.plane(hx, hy))
    assert hi[0] == PLANE_EXTENT and lo[2] == hi[2] == 0
    v, _ = meshes.heightfield(*hfield(model, 0))
    lo, hi = v.min(0), v.max(0)
    np.testing.assert_allclose([lo[0], hi[0], lo[1], hi[1]], [-1.5, 1.5, -1, 1], atol=1e-6)
    assert hi[2] == pytest.approx(0.3) and lo[2] == pytest.approx(-0.1)  # elev_z, base_z


def test_both_viewers_draw_the_same_terrain(model):
    """The Rerun recorder draws the heightfield's top surface, the viser viewer the solid: the
    solid starts with exactly that surface, and its vertices lie on the data (row 0 at −y)."""
    data, size = hfield(model, 0)
    top_v, top_f = meshes.heightfield_surface(data, size)
    solid_v, solid_f = meshes.heightfield(data, size)
    assert len(top_v) == data.size and len(top_f) == 2 * (data.shape[0] - 1) * (data.shape[1] - 1)
    np.testing.assert_array_equal(solid_v[: len(top_v)], top_v)
    np.testing.assert_array_equal(solid_f[: len(top_f)], top_f)
    np.testing.assert_allclose(top_v[:, 2], data.ravel() * size[2], rtol=1e-6)
    assert np.all(top_v[: data.shape[1], 1] == pytest.approx(-size[1]))  # row 0 at −y


def test_colours_visibility_and_meshes_come_from_the_model(model):
    floor = geom_id(model, "floor")
    np.testing.assert_allclose(geom_rgba(model, floor), [0, 0, 1, 1])  # from the material
    shown = visible_geoms(model)
    assert geom_id(model, "hidden") not in shown  # group 4
    assert geom_id(model, "clear") not in shown  # alpha 0
    assert len(shown) == model.ngeom - 2
    tet = geom_id(model, "tet")
    v, f = mesh_arrays(model, int(model.geom_dataid[tet]))
    assert v.shape == (4, 3) and f.shape == (4, 3) and v.dtype == np.float32
