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

Colours, plane extents, mesh and heightfield data are read by ``trainer.scene.model`` and the
triangles built by ``trainer.scene.meshes``, as for the viser viewer. Every geom is logged,
also those in the groups MuJoCo's viewer hides (the viser viewer leaves those out).

Entities: ``<root>/<body>`` carries the body's world pose per step (bodies are flat under the
root because xpos/xquat are world poses), ``<root>/<body>/<geom>`` the geom's static local pose
and shape. MuJoCo quaternions are (w, x, y, z); Rerun's are (x, y, z, w): ``xyzw`` converts.
Textures are not carried over (a textured geom shows its material colour).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
import rerun as rr

from trainer.scene import meshes
from trainer.scene.model import clean_name, geom_rgba, hfield, mesh_arrays, plane_half_extents

_G = mujoco.mjtGeom


def xyzw(wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo (w, x, y, z) quaternions [..., 4] → Rerun (x, y, z, w)."""
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int, prefix: str) -> str:
    clean = clean_name(model, obj, i)  # entity path parts: readable and free of separators
    return f"{prefix}{i}_{clean}" if clean else f"{prefix}{i}"


def body_entity(model: mujoco.MjModel, b: int, root: str = "world") -> str:
    return f"{root}/{_name(model, mujoco.mjtObj.mjOBJ_BODY, b, 'body')}"


def geom_entity(model: mujoco.MjModel, g: int, root: str = "world") -> str:
    body = body_entity(model, int(model.geom_bodyid[g]), root)
    return f"{body}/{_name(model, mujoco.mjtObj.mjOBJ_GEOM, g, 'geom')}"


def _u8(rgba: np.ndarray) -> np.ndarray:
    return np.clip(np.round(np.asarray(rgba, np.float64) * 255), 0, 255).astype(np.uint8)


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
        verts, tris = meshes.plane(*plane_half_extents(model, g))
    elif kind == _G.mjGEOM_MESH:
        verts, tris = mesh_arrays(model, int(model.geom_dataid[g]))
    elif kind == _G.mjGEOM_HFIELD:
        verts, tris = meshes.heightfield_surface(*hfield(model, int(model.geom_dataid[g])))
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
