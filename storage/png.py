"""PNG files written with zlib alone: the λ heatmaps a trainer records and the images a script
logs (`anycost.start_run(...).log_image`). numpy is imported by the call, not by the module: the
backend imports storage/ without it."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import Any

# colour type of the PNG header by the number of channels: grey, grey+alpha, RGB, RGBA
_COLOUR_TYPE = {1: 0, 2: 4, 3: 2, 4: 6}


def as_uint8_image(image: Any) -> Any:
    """An image as uint8 [H, W, C] (C in 1–4): uint8 as it is, floats read as 0–1 and clipped;
    ValueError naming the shape or dtype for anything else."""
    import numpy as np

    a = np.asarray(image)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[2] not in _COLOUR_TYPE or 0 in a.shape[:2]:
        raise ValueError(f"an image is [H, W] or [H, W, 1–4 channels], not {list(a.shape)}")
    if a.dtype == np.uint8:
        return np.ascontiguousarray(a)
    if a.dtype.kind == "b" or np.issubdtype(a.dtype, np.floating):
        return np.ascontiguousarray(np.round(np.clip(a, 0.0, 1.0) * 255).astype(np.uint8))
    raise ValueError(f"image values must be uint8, or floats in [0, 1]; got {a.dtype}")


def write_png(path: str | Path, image: Any) -> None:
    """Write an image (`as_uint8_image`'s forms) as an 8-bit PNG (zlib, no filter)."""
    pixels = as_uint8_image(image)
    h, w, c = pixels.shape
    raw = b"".join(b"\x00" + pixels[r].tobytes() for r in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        body = tag + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", w, h, 8, _COLOUR_TYPE[c], 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
    png += chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    Path(path).write_bytes(png)
