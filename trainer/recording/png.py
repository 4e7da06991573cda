"""λ(s) heatmaps as PNG files (artifact kind "lambda-heatmap"), written with zlib alone.

The image is ``trainer.scene.heatmap.heatmap_image``'s, the one the viser viewer draws live: a
grid [ny, nx] whose row 0 is the lowest y, flipped so that y grows upwards.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from storage.png import write_png
from trainer.scene.heatmap import heatmap_image


def heatmap_png(
    path: str | Path, values: np.ndarray, low: float, high: float, cell_px: int = 8
) -> None:
    """Save a λ grid [ny, nx] (row 0 = lowest y) as a PNG with y upwards, `cell_px` per cell."""
    write_png(path, heatmap_image(values, low, high, cell_px))
