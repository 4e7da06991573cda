"""λ(s) heatmaps: a grid over the task's two heatmap axes, the inputs it probes, and its image.

The grid sweeps ``TaskSpec.heatmap`` (x = the first axis, y = the second) with every other input
held at one reference state; ``HeatmapDim.apply`` writes each swept value (angles as their
(cos, sin) pair, the goal z into the goal). Values come back as an array [ny, nx] whose row 0 is
the *lowest* y, as in a plot; the image flips it so that y grows upwards. The Rerun recorder
saves the image as a PNG, the viser viewer draws it live with a marker at the current state.
numpy only.
"""

from __future__ import annotations

import math

import numpy as np

from trainer.scene.colormap import upscale, viridis
from trainer.task_specs import HeatmapDim

Axes = tuple[HeatmapDim, HeatmapDim]


def grid_inputs(
    dims: Axes, ref_obs: np.ndarray, ref_goal: np.ndarray, shape: tuple[int, int]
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


def axis_value(dim: HeatmapDim, obs: np.ndarray, goal: np.ndarray) -> float:
    """Where one input sits on a heatmap axis (the inverse of ``HeatmapDim.apply``)."""
    if dim.kind == "goal":
        return float(goal[0])
    if dim.kind == "angle":
        return math.atan2(float(obs[dim.index + 1]), float(obs[dim.index]))
    return float(obs[dim.index])


def heatmap_image(values: np.ndarray, low: float, high: float, cell_px: int) -> np.ndarray:
    """uint8 RGB of a grid [ny, nx] (row 0 = lowest y) with y upwards, `cell_px` per cell.

    For a λ' grid over [λ'_min, λ'_max] the scale is logarithmic in λ = exp(λ'), which spans
    orders of magnitude between its bounds.
    """
    return upscale(viridis(np.flipud(values), low, high), cell_px)


def heatmap_metadata(dims: Axes, shape: tuple[int, int], low: float, high: float) -> dict:
    """What a reader needs to label the image: axes, ranges, grid shape and colour scale."""
    axes = {
        key: {"name": d.name, "low": d.low, "high": d.high, "points": n}
        for key, d, n in zip(("x", "y"), dims, shape, strict=True)
    }
    return {**axes, "value": "lambda' (log multiplier)", "value_range": [low, high]}
