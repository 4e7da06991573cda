"""MuJoCo model → Rerun 3D scene: one archetype per geom, posed in its body's frame.

Every geom type MuJoCo renders is converted, with its colour:

    plane      Mesh3D quad of half-extents size[0:2]; a 0 extent (infinite) becomes a finite
               quad spanning the model, and untextured planes are drawn too
    box        Boxes3D(half_sizes=size)
    sphere     Ellipsoids3D(half_sizes=[r, r, r])
    ellipsoid  Ellipsoids3D(half_sizes=size)
    capsule    Capsules3D(length 2h, radius r), shifted by −h: Rerun's capsule runs from its
               origin along +z, MuJoCo's is centred
    cylinder   Cylinders3D(length 2h, radius r), centred as in MuJoCo
    mesh       Mesh3D of mesh_vert / mesh_face (MuJoCo stores them in the geom's frame)
    hfield     Mesh3D grid over [−rx, rx] × [−ry, ry], z = data · elevation (row 0 at −y)

Entities: ``<root>/<body>`` carries the body's world pose per step (bodies are flat under the
root because xpos/xquat are world poses), ``<root>/<body>/<geom>`` the geom's static local pose
and shape. MuJoCo quaternions are (w, x, y, z); Rerun's are (x, y, z, w): ``xyzw`` converts.
Textures are not carried over (a textured geom shows its material colour).
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import mujoco
import numpy as np
import rerun as rr

DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], dtype=np.float32)
"""MuJoCo's default geom rgba: a geom still at it takes its material's colour"""

_G = mujoco.mjtGeom


def xyzw(wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo (w, x, y, z) quaternions [..., 4] → Rerun (x, y, z, w)."""
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int, prefix: str) -> str:
    name = mujoco.mj_id2name(model, obj, i) or ""
    # Entity path parts: keep them readable and free of separators.
    clean = re.sub(r"[^A-Za-z0-9_\-]", "_", name)
    return f"{prefix}{i}_{clean}" if clean else f"{prefix}{i}"


def body_entity(model: mujoco.MjModel, b: int, root: str = "world") -> str:
    return f"{root}/{_name(model, mujoco.mjtObj.mjOBJ_BODY, b, 'body')}"


def geom_entity(model: mujoco.MjModel, g: int, root: str = "world") -> str:
    body = body_entity(model, int(model.geom_bodyid[g]), root)
    return f"{body}/{_name(model, mujoco.mjtObj.mjOBJ_GEOM, g, 'geom')}"


def geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    """The colour MuJoCo draws: the geom's rgba, or its material's when the geom keeps the default."""
    rgba = np.asarray(model.geom_rgba[g], dtype=np.float32)
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, DEFAULT_RGBA):
        rgba = np.asarray(model.mat_rgba[mat], dtype=np.float32)
    return rgba


def _u8(rgba: np.ndarray) -> np.ndarray:
    return np.clip(np.round(np.asarray(rgba, np.float64) * 255), 0, 255).astype(np.uint8)


def plane_half_extents(model: mujoco.MjModel, g: int) -> tuple[float, float]:
    """size[0:2] of a plane; an infinite (0) side spans the model (at least 10 m each way)."""
    span = max(10.0, 2.0 * float(model.stat.extent))
    sx, sy = (float(v) for v in model.geom_size[g, :2])
    return (sx if sx > 0 else span, sy if sy > 0 else span)


def _quad(hx: float, hy: float) -> tuple[np.ndarray, np.ndarray]:
    verts = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]], np.float32)
    return verts, np.array([[0, 1, 2], [0, 2, 3]], np.uint32)


def hfield_mesh(model: mujoco.MjModel, h: int) -> tuple[np.ndarray, np.ndarray]:
    """(vertices [nrow·ncol, 3], triangles) of heightfield `h`'s top surface."""
    nrow, ncol = int(model.hfield_nrow[h]), int(model.hfield_ncol[h])
    rx, ry, elev, _base = (float(v) for v in model.hfield_size[h])
    adr = int(model.hfield_adr[h])
    z = np.asarray(model.hfield_data[adr : adr + nrow * ncol], np.float32).reshape(nrow, ncol)
    ys, xs = np.meshgrid(np.linspace(-ry, ry, nrow), np.linspace(-rx, rx, ncol), indexing="ij")
    verts = np.stack([xs, ys, z * elev], -1).reshape(-1, 3).astype(np.float32)
    i, j = np.meshgrid(np.arange(nrow - 1), np.arange(ncol - 1), indexing="ij")
    a = (i * ncol + j).ravel()
    b, c, d = a + 1, a + ncol, a + ncol + 1
    tris = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)]).astype(np.uint32)
    return verts, tris


def mesh_arrays(model: mujoco.MjModel, m: int) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, triangles) of mesh `m`, in the frame of the geoms that use it."""
    va, vn = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
    fa, fn = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
    verts = np.asarray(model.mesh_vert[va : va + vn], np.float32)
    return verts, np.asarray(model.mesh_face[fa : fa + fn], np.uint32)


def geom_archetype(model: mujoco.MjModel, g: int) -> rr.AsComponents:
    """The Rerun archetype drawing geom `g` in its own frame; ValueError for unknown types."""
    kind = int(model.geom_type[g])
    size = np.asarray(model.geom_size[g], np.float32)
    color = _u8(geom_rgba(model, g))
    if kind == _G.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[color], fill_mode="solid")
    if kind == _G.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode="solid")
    if kind == _G.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[color], fill_mode="solid")
    if kind == _G.mjGEOM_CAPSULE:
        r, h = float(size[0]), float(size[1])
        return rr.Capsules3D(lengths=[2 * h], radii=[r], translations=[[0, 0, -h]], colors=[color])
    if kind == _G.mjGEOM_CYLINDER:
        r, h = float(size[0]), float(size[1])
        return rr.Cylinders3D(lengths=[2 * h], radii=[r], colors=[color], fill_mode="solid")
    if kind == _G.mjGEOM_PLANE:
        verts, tris = _quad(*plane_half_extents(model, g))
    elif kind == _G.mjGEOM_MESH:
        verts, tris = mesh_arrays(model, int(model.geom_dataid[g]))
    elif kind == _G.mjGEOM_HFIELD:
        verts, tris = hfield_mesh(model, int(model.geom_dataid[g]))
    else:
        raise ValueError(f"geom {g}: type {kind} has no Rerun conversion")
    return rr.Mesh3D(vertex_positions=verts, triangle_indices=tris, albedo_factor=color)


def log_scene(rec: rr.RecordingStream, model: mujoco.MjModel, root: str = "world") -> list[str]:
    """Log every geom (shape and local pose) as static data; returns the geom entity paths."""
    rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    paths = []
    for g in range(model.ngeom):
        path = geom_entity(model, g, root)
        rec.log(path, geom_archetype(model, g), static=True)
        rec.log(
            path,
            rr.Transform3D(translation=model.geom_pos[g], quaternion=xyzw(model.geom_quat[g])),
            static=True,
        )
        paths.append(path)
    return paths


def send_body_poses(
    rec: rr.RecordingStream,
    model: mujoco.MjModel,
    xpos: np.ndarray,
    xquat: np.ndarray,
    indexes: Sequence[rr.TimeColumn],
    root: str = "world",
) -> None:
    """Body world poses over an episode: xpos [T, nbody, 3], xquat [T, nbody, 4] (wxyz).

    Bodies welded to the world get one static pose; the others one row per step, sent as
    columns (one call per body instead of one per body and step).
    """
    q = xyzw(xquat)
    for b in range(model.nbody):
        path = body_entity(model, b, root)
        if int(model.body_weldid[b]) == 0:
            rec.log(path, rr.Transform3D(translation=xpos[0, b], quaternion=q[0, b]), static=True)
            continue
        cols = rr.Transform3D.columns(translation=xpos[:, b], quaternion=q[:, b])
        rec.send_columns(path, indexes=list(indexes), columns=cols)


def camera(model: mujoco.MjModel, xpos: np.ndarray, root: str = "world") -> tuple[str, tuple]:
    """(entity to track, (eye position, look target)) framing the moving bodies at step 0.

    The tracked body is the first one not welded to the world (the root of the agent); the
    eye looks at it from the side (−y) and a little above, far enough to see all moving bodies.
    """
    moving = [b for b in range(model.nbody) if int(model.body_weldid[b]) != 0]
    if not moving:
        return body_entity(model, 0, root), (np.array([0.0, -3.0, 1.0]), np.zeros(3))
    target = np.asarray(xpos[0, moving[0]], np.float64)
    spread = float(np.ptp(xpos[0, moving], axis=0).max()) if len(moving) > 1 else 0.5
    dist = max(2.5, 3.0 * spread)
    eye = target + np.array([0.0, -dist, 0.4 * dist])
    return body_entity(model, moving[0], root), (eye, target)
