"""The MuJoCo model as a viser scene: one node per visible geom, posed from MjData each frame.

Every geom of MuJoCo's default visible groups (0–2) with a non-zero alpha becomes a scene node
``/mj/g<id>_<name>`` of its type (box and sphere through viser's primitives; ellipsoid, capsule,
cylinder, plane, heightfield and mesh as numpy meshes from ``trainer.scene.meshes``) in its
colour, as ``trainer.scene.model`` reads it (the Rerun recorder reads the same). Nodes are
posed in the frame of ``/mj`` from ``geom_xpos``/``geom_xmat``; geoms welded to the world are
posed once, the rest on every ``update`` inside one ``server.atomic()`` block, so a client
applies a frame's poses together. ``/mj`` itself can follow a body along x (a camera that keeps
a running robot in view) without changing any geom's pose relative to it.
"""

from __future__ import annotations

import mujoco
import numpy as np
import viser
import viser.transforms as vtf

from trainer.scene import meshes
from trainer.scene.model import (
    clean_name,
    geom_rgba,
    hfield,
    mesh_arrays,
    plane_half_extents,
    visible_geoms,
)

ROOT = "/mj"


def node_name(model: mujoco.MjModel, g: int) -> str:
    return f"{ROOT}/g{g:03d}_{clean_name(model, mujoco.mjtObj.mjOBJ_GEOM, g)}".rstrip("_")


def _add_geom(scene: viser.SceneApi, model: mujoco.MjModel, g: int, name: str, shadows: bool):
    """One scene node for geom ``g`` in its own frame (pose set by the caller)."""
    kind = mujoco.mjtGeom(int(model.geom_type[g]))
    size = np.asarray(model.geom_size[g], np.float64)
    rgba = geom_rgba(model, g)
    color = tuple(int(round(c * 255)) for c in rgba[:3])
    look = dict(
        color=color, opacity=None if rgba[3] >= 1.0 else float(rgba[3]),
        cast_shadow=shadows, receive_shadow=shadows,
    )  # fmt: skip
    G = mujoco.mjtGeom
    if kind == G.mjGEOM_BOX:
        return scene.add_box(name, dimensions=tuple(2 * size), **look)
    if kind == G.mjGEOM_SPHERE:
        return scene.add_icosphere(name, radius=float(size[0]), **look)
    if kind == G.mjGEOM_ELLIPSOID:
        mesh = meshes.ellipsoid(size)
    elif kind == G.mjGEOM_CAPSULE:
        mesh = meshes.capsule(size[0], size[1])
    elif kind == G.mjGEOM_CYLINDER:
        mesh = meshes.cylinder(size[0], size[1])
    elif kind == G.mjGEOM_PLANE:
        mesh = meshes.plane(*plane_half_extents(model, g))
    elif kind == G.mjGEOM_HFIELD:
        mesh = meshes.heightfield(*hfield(model, int(model.geom_dataid[g])))
    elif kind in (G.mjGEOM_MESH, G.mjGEOM_SDF) and model.geom_dataid[g] >= 0:
        mesh = mesh_arrays(model, int(model.geom_dataid[g]))
    else:  # a geom type with no surface to draw (e.g. a mesh-less SDF): a small marker
        return scene.add_icosphere(name, radius=0.01, **look)
    handle = scene.add_mesh_simple(
        name, *mesh, **look, material="toon3" if kind == G.mjGEOM_PLANE else "standard"
    )
    if kind == G.mjGEOM_PLANE:
        # MuJoCo floors carry a checker texture; grid lines give the same sense of motion.
        # Plain line segments, not viser's grid shader: that one re-shades every floor pixel,
        # which a software-rendering browser pays for in frame rate.
        scene.add_line_segments(
            f"{name}/grid", meshes.grid_lines(*plane_half_extents(model, g)),
            colors=(160, 160, 160), thickness=1.0, thickness_units="screen", position=(0.0, 0.0, 1e-3),
        )  # fmt: skip
    return handle


def world_poses(data: mujoco.MjData, geoms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(positions [n, 3], wxyz [n, 4]) of ``geoms`` in the world frame."""
    mats = np.asarray(data.geom_xmat[geoms]).reshape(-1, 3, 3)
    return np.asarray(data.geom_xpos[geoms]), vtf.SO3.from_matrix(mats).wxyz


class MujocoScene:
    """The scene nodes of one model, and the per-frame pose update."""

    def __init__(
        self,
        server: viser.ViserServer,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        shadows: bool = False,
    ) -> None:
        """``shadows`` off by default: shadow maps cost a software-rendering browser (no GPU)
        most of its frame rate (bench/viewer.py)."""
        self.server, self.model = server, model
        server.scene.set_up_direction("+z")
        server.scene.configure_default_lights(enabled=True, cast_shadow=shadows)
        # Image-based lighting re-shades every pixel with the HDRI: in a software-rendering
        # browser it drops a continuously posed scene from ~15 to <1 frame/s.
        server.scene.configure_environment_map(hdri=None)
        self.geoms = visible_geoms(model)
        self.names = [node_name(model, g) for g in self.geoms]
        self.root = server.scene.add_frame(ROOT, show_axes=False)
        self.handles = [
            _add_geom(server.scene, model, g, n, shadows)
            for g, n in zip(self.geoms, self.names, strict=True)
        ]
        # Welded to the world body: posed once below, never again.
        static = np.array([model.body_weldid[model.geom_bodyid[g]] == 0 for g in self.geoms])
        self._moving = np.flatnonzero(~static)
        self._moving_geoms = np.asarray(self.geoms, np.int64)[self._moving]
        self.follow_body: int | None = None
        self.frames = 0
        pos, wxyz = world_poses(data, np.asarray(self.geoms, np.int64))
        with server.atomic():
            for h, p, q in zip(self.handles, pos, wxyz, strict=True):
                h.position, h.wxyz = p, q

    def update(self, data: mujoco.MjData) -> None:
        """Pose every moving geom from ``data`` (after mj_forward or mj_step), atomically."""
        pos, wxyz = world_poses(data, self._moving_geoms)
        with self.server.atomic():
            for i, p, q in zip(self._moving, pos, wxyz, strict=True):
                h = self.handles[i]
                h.position, h.wxyz = p, q
            if self.follow_body is not None:
                self.root.position = (-float(data.xpos[self.follow_body, 0]), 0.0, 0.0)
        self.frames += 1

    def poses(self) -> dict[str, list[float]]:
        """Node name → [x, y, z, qw, qx, qy, qz] as last sent (relative to ``/mj``)."""
        return {
            n: [*map(float, h.position), *map(float, h.wxyz)]
            for n, h in zip(self.names, self.handles, strict=True)
        }
