"""λ(s) heatmaps as PNG files (artifact kind "lambda-heatmap"), written with zlib alone.

The image is ``trainer.scene.heatmap.heatmap_image``'s, the one the viser viewer draws live: a
grid [ny, nx] whose row 0 is the lowest y, flipped so that y grows upwards.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from trainer.scene.heatmap import heatmap_image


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
    write_png(path, heatmap_image(values, low, high, cell_px))
