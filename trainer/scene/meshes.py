"""Triangle meshes, built with numpy, for the MuJoCo geom types a viewer has no primitive for.

Every builder returns ``(vertices float32[V, 3], faces uint32[F, 3])`` in the geom's own frame,
with MuJoCo's conventions: capsules and cylinders run along the local z axis and are centred
(half-length ``size[1]``), ellipsoids have semi-axes ``size``, a plane lies in z = 0 with
half-extents ``size[:2]`` (``model.plane_half_extents`` makes an infinite side finite), and a
heightfield is a grid over ``[-rx, rx] × [-ry, ry]`` with heights ``data · elev_z`` above a base
box of depth ``base_z`` (``model.hfield`` reads both). Faces are wound counter-clockwise seen
from outside (three.js front faces).
"""

from __future__ import annotations

import numpy as np

Mesh = tuple[np.ndarray, np.ndarray]


def _pack(vertices: np.ndarray, faces: np.ndarray) -> Mesh:
    return np.ascontiguousarray(vertices, np.float32), np.ascontiguousarray(faces, np.uint32)


def _lathe(profile_r: np.ndarray, profile_z: np.ndarray, segments: int) -> Mesh:
    """Surface of revolution about z through the (r, z) profile, bottom (r = 0) to top.

    The first and last profile points must have r = 0 (the poles): they become single
    vertices, so the surface is closed and has no degenerate triangles.
    """
    theta = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    rings = len(profile_r) - 2  # without the two poles
    ring_r, ring_z = profile_r[1:-1], profile_z[1:-1]
    ring = np.stack(
        [
            ring_r[:, None] * np.cos(theta)[None, :],
            ring_r[:, None] * np.sin(theta)[None, :],
            np.broadcast_to(ring_z[:, None], (rings, segments)),
        ],
        -1,
    ).reshape(-1, 3)
    bottom, top = len(ring), len(ring) + 1
    vertices = np.concatenate([ring, [[0, 0, profile_z[0]]], [[0, 0, profile_z[-1]]]])
    j = np.arange(segments)
    jn = (j + 1) % segments
    faces = []
    for i in range(rings - 1):  # quads between ring i and ring i + 1, as two triangles
        a, b = i * segments + j, i * segments + jn
        c, d = (i + 1) * segments + jn, (i + 1) * segments + j
        faces += [np.stack([a, b, c], 1), np.stack([a, c, d], 1)]
    faces.append(np.stack([np.full(segments, bottom), jn, j], 1))  # bottom fan, facing -z
    last = (rings - 1) * segments
    faces.append(np.stack([np.full(segments, top), last + j, last + jn], 1))
    return _pack(vertices, np.concatenate(faces))


def capsule(radius: float, half_length: float, segments: int = 16, cap_rings: int = 6) -> Mesh:
    """Cylinder of ``radius`` from z = -half_length to +half_length with hemispherical caps."""
    phi = np.linspace(-np.pi / 2, 0.0, cap_rings + 1)  # bottom cap, pole to equator
    r_cap, z_cap = radius * np.cos(phi), radius * np.sin(phi)
    profile_r = np.concatenate([r_cap, r_cap[::-1]])
    profile_z = np.concatenate([z_cap - half_length, -z_cap[::-1] + half_length])
    profile_r[0] = profile_r[-1] = 0.0
    return _lathe(profile_r, profile_z, segments)


def cylinder(radius: float, half_length: float, segments: int = 24) -> Mesh:
    """Closed cylinder along z, centred: caps are fans around the two poles."""
    h = half_length
    return _lathe(np.array([0.0, radius, radius, 0.0]), np.array([-h, -h, h, h]), segments)


def ellipsoid(semi_axes: np.ndarray, segments: int = 20, rings: int = 12) -> Mesh:
    """Unit sphere scaled by the three semi-axes."""
    phi = np.linspace(-np.pi / 2, np.pi / 2, rings + 1)
    vertices, faces = _lathe(np.cos(phi), np.sin(phi), segments)
    return _pack(vertices * np.asarray(semi_axes, np.float32)[None, :], faces)


def plane(hx: float, hy: float) -> Mesh:
    """Quad in z = 0 facing +z with these (finite) half-extents."""
    vertices = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]], np.float32)
    return _pack(vertices, np.array([[0, 1, 2], [0, 2, 3]]))


def grid_lines(hx: float, hy: float, max_lines: int = 100) -> np.ndarray:
    """Line segments [N, 2, 3] of a grid over a plane in z = 0 of half-extents (hx, hy): every
    metre, or coarser (whole metres) so that neither direction has more than ``max_lines``."""
    spacing = float(max(1.0, np.ceil(2 * max(hx, hy) / max_lines)))
    xs = np.arange(-np.floor(hx / spacing), np.floor(hx / spacing) + 1) * spacing
    ys = np.arange(-np.floor(hy / spacing), np.floor(hy / spacing) + 1) * spacing
    along_y = [[[x, -hy, 0.0], [x, hy, 0.0]] for x in xs]
    along_x = [[[-hx, y, 0.0], [hx, y, 0.0]] for y in ys]
    return np.asarray(along_y + along_x, np.float32)


def heightfield_surface(data: np.ndarray, size: np.ndarray) -> Mesh:
    """Top surface of a heightfield: ``data`` [nrow, ncol] in [0, 1], row 0 at -y; one vertex
    per sample (row-major) and two triangles per grid cell. ``size`` is (rx, ry, elev_z, base_z)."""
    rx, ry, elev, _base = (float(v) for v in size)
    nrow, ncol = data.shape
    gx, gy = np.meshgrid(np.linspace(-rx, rx, ncol), np.linspace(-ry, ry, nrow))  # [nrow, ncol]
    top = np.stack([gx, gy, np.asarray(data, np.float64) * elev], -1).reshape(-1, 3)
    idx = np.arange(nrow * ncol).reshape(nrow, ncol)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    return _pack(top, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]))


def heightfield(data: np.ndarray, size: np.ndarray) -> Mesh:
    """The heightfield as a solid: its top surface, and the base box below z = 0 as a closed
    skirt, so the terrain reads as solid from the side."""
    top, surface = heightfield_surface(data, size)
    base = float(size[3])
    nrow, ncol = data.shape
    idx = np.arange(nrow * ncol).reshape(nrow, ncol)
    faces = [surface]
    # Skirt: the border of the top surface down to z = -base, walked counter-clockwise.
    border = np.concatenate([idx[0, :], idx[1:, -1], idx[-1, -2::-1], idx[-2:0:-1, 0]])
    low = top[border].copy()
    low[:, 2] = -base
    first_low = len(top)
    n = len(border)
    k = np.arange(n)
    kn = (k + 1) % n
    faces += [
        np.stack([border[k], first_low + k, first_low + kn], 1),
        np.stack([border[k], first_low + kn, border[kn]], 1),
    ]
    bottom_centre = first_low + n
    faces.append(np.stack([np.full(n, bottom_centre), first_low + kn, first_low + k], 1))
    vertices = np.concatenate([top, low, [[0.0, 0.0, -base]]])
    return _pack(vertices, np.concatenate(faces))
