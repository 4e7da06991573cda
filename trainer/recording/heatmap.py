"""λ(s) heatmap inputs and images: a grid over the task's two heatmap dimensions, and its PNG.

The grid sweeps ``TaskSpec.heatmap`` (x = the first dimension, y = the second) with every other
input held at one reference state; ``HeatmapDim.apply`` writes each swept value (angles as their
(cos, sin) pair, the goal z into the goal). Values come back as an array [ny, nx] whose row 0 is
the *lowest* y, as in a plot; the PNG flips it so that y grows upwards. numpy only.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from trainer.task_specs import HeatmapDim

# Viridis anchors (every 1/8 of the scale), interpolated linearly: close enough for a heatmap
# and no plotting library needed.
_VIRIDIS = np.array(
    [
        [68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
        [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37],
    ],
    dtype=np.float64,
)  # fmt: skip


def grid_inputs(
    dims: tuple[HeatmapDim, HeatmapDim],
    ref_obs: np.ndarray,
    ref_goal: np.ndarray,
    shape: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray]:
    """(obs [ny·nx, D], goal [ny·nx, G]) for a grid of shape (nx, ny), row-major from low y."""
    nx, ny = shape
    xs, ys = dims[0].grid(nx), dims[1].grid(ny)
    obs = np.repeat(np.asarray(ref_obs, np.float32)[None], nx * ny, 0)
    goal = np.repeat(np.asarray(ref_goal, np.float32)[None], nx * ny, 0)
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            row = i * nx + j
            dims[0].apply(obs[row], goal[row], x)
            dims[1].apply(obs[row], goal[row], y)
    return obs, goal


def viridis(values: np.ndarray, low: float, high: float) -> np.ndarray:
    """uint8 RGB [..., 3] of `values` mapped from [low, high] onto viridis (clipped)."""
    t = np.clip((np.asarray(values, np.float64) - low) / max(high - low, 1e-12), 0.0, 1.0)
    pos = t * (len(_VIRIDIS) - 1)
    i = np.minimum(pos.astype(int), len(_VIRIDIS) - 2)
    frac = (pos - i)[..., None]
    rgb = _VIRIDIS[i] * (1 - frac) + _VIRIDIS[i + 1] * frac
    return np.round(rgb).astype(np.uint8)


def write_png(path: str | Path, rgb: np.ndarray) -> None:
    """Write an 8-bit RGB image [H, W, 3] as PNG (zlib, no filter)."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[r].tobytes() for r in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        body = tag + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
    png += chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    Path(path).write_bytes(png)


def heatmap_png(
    path: str | Path, values: np.ndarray, low: float, high: float, cell_px: int = 8
) -> None:
    """Save a λ grid [ny, nx] (row 0 = lowest y) as a PNG with y upwards, `cell_px` per cell."""
    rgb = viridis(np.flipud(values), low, high)
    write_png(path, np.repeat(np.repeat(rgb, cell_px, 0), cell_px, 1))


def heatmap_metadata(
    dims: tuple[HeatmapDim, HeatmapDim], shape: tuple[int, int], low: float, high: float
) -> dict:
    """What a reader needs to label the image: axes, ranges, grid shape and colour scale."""
    axes = {
        key: {"name": d.name, "low": d.low, "high": d.high, "points": n}
        for key, d, n in zip(("x", "y"), dims, shape, strict=True)
    }
    return {**axes, "value": "lambda' (log multiplier)", "value_range": [low, high]}
