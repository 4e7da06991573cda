"""Viridis, the colour scale of every λ heatmap (the Rerun recorder's PNGs, the viser viewer's
live panel), with numpy alone: no plotting library in the venv."""

from __future__ import annotations

import numpy as np

# Matplotlib's viridis at 9 stops (every 1/8 of the scale), interpolated linearly: close
# enough for a heatmap.
_VIRIDIS = np.array(
    [
        [68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
        [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37],
    ],
    dtype=np.float64,
)  # fmt: skip
NAN_GREY = 128
"""the grey of a cell without a value"""


def viridis(values: np.ndarray, low: float, high: float) -> np.ndarray:
    """uint8 RGB [..., 3] of `values` mapped from [low, high] onto viridis (clipped); NaN → grey."""
    values = np.asarray(values, np.float64)
    t = np.clip((values - low) / max(high - low, 1e-12), 0.0, 1.0)
    pos = np.nan_to_num(t) * (len(_VIRIDIS) - 1)
    i = np.minimum(pos.astype(int), len(_VIRIDIS) - 2)
    frac = (pos - i)[..., None]
    rgb = np.round(_VIRIDIS[i] * (1 - frac) + _VIRIDIS[i + 1] * frac)
    rgb[~np.isfinite(values)] = NAN_GREY
    return rgb.astype(np.uint8)


def upscale(img: np.ndarray, factor: int) -> np.ndarray:
    """Each pixel of `img` [H, W, ...] as a factor × factor block."""
    return np.repeat(np.repeat(img, factor, 0), factor, 1)
