"""What a MuJoCo model says about drawing it, read the same way by both viewers.

MuJoCo's own renderer decides a geom's colour (its rgba, or its material's when the rgba is left
at the default), which geoms show (groups 0–2, alpha above 0), how large an infinite plane is
(size 0: no bound) and where a mesh's or heightfield's data lie; each function here reads one
of those facts. Shapes are in the geom's own frame, as MuJoCo stores them.
"""

from __future__ import annotations

import re

import mujoco
import numpy as np

DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], np.float32)
"""MuJoCo's default geom rgba: a geom still at it takes its material's colour"""

PLANE_EXTENT = 20.0
"""least half-extent (m) of an infinite plane side (MuJoCo size 0), drawn as a finite quad"""

VISIBLE_GROUPS = 2
"""MuJoCo's viewer shows geom groups 0 … 2 by default"""


def geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    """The colour MuJoCo draws: the geom's rgba, or its material's when the geom keeps the default."""
    rgba = np.asarray(model.geom_rgba[g], np.float32)
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, DEFAULT_RGBA):
        return np.asarray(model.mat_rgba[mat], np.float32)
    return rgba


def visible_geoms(model: mujoco.MjModel) -> list[int]:
    """Geoms MuJoCo's viewer draws by default: groups 0–2, alpha above 0."""
    return [
        g
        for g in range(model.ngeom)
        if model.geom_group[g] <= VISIBLE_GROUPS and geom_rgba(model, g)[3] > 0.0
    ]


def clean_name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int) -> str:
    """Object `i`'s name as one path part: letters, digits, ``_`` and ``-`` ("" if unnamed)."""
    return re.sub(r"[^A-Za-z0-9_\-]", "_", mujoco.mj_id2name(model, obj, i) or "")


def plane_half_extents(model: mujoco.MjModel, g: int) -> tuple[float, float]:
    """size[0:2] of a plane; an infinite (0) side spans the model, at least PLANE_EXTENT."""
    span = max(PLANE_EXTENT, 2.0 * float(model.stat.extent))
    sx, sy = (float(v) for v in model.geom_size[g, :2])
    return (sx if sx > 0 else span, sy if sy > 0 else span)


def mesh_arrays(model: mujoco.MjModel, m: int) -> tuple[np.ndarray, np.ndarray]:
    """(vertices float32[V, 3], faces uint32[F, 3]) of mesh `m`, in the frame of the geoms that
    use it (MuJoCo moves the vertices into the mesh's inertial frame; the geom pose compensates)."""
    va, vn = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
    fa, fn = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
    verts = np.ascontiguousarray(model.mesh_vert[va : va + vn], np.float32)
    return verts, np.ascontiguousarray(model.mesh_face[fa : fa + fn], np.uint32)


def hfield(model: mujoco.MjModel, h: int) -> tuple[np.ndarray, np.ndarray]:
    """(heights [nrow, ncol] in [0, 1] (row 0 at −y), size (rx, ry, elev_z, base_z)) of
    heightfield `h`: what ``meshes.heightfield_surface`` and ``meshes.heightfield`` take."""
    nrow, ncol = int(model.hfield_nrow[h]), int(model.hfield_ncol[h])
    adr = int(model.hfield_adr[h])
    data = np.asarray(model.hfield_data[adr : adr + nrow * ncol], np.float32).reshape(nrow, ncol)
    return data, np.asarray(model.hfield_size[h], np.float64)
