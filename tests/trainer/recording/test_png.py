"""λ(s) heatmap PNGs: a valid file, y upwards, viridis colours."""

from __future__ import annotations

import struct
import zlib

import numpy as np

from trainer.recording.png import heatmap_png
from trainer.scene.colormap import viridis


def _read_png(path) -> np.ndarray:
    data = path.read_bytes()
    w, h = struct.unpack(">II", data[16:24])
    idat, i = b"", 8
    while i < len(data):
        n = struct.unpack(">I", data[i : i + 4])[0]
        if data[i + 4 : i + 8] == b"IDAT":
            idat += data[i + 8 : i + 8 + n]
        i += 12 + n
    rows = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + 3 * w)
    assert np.all(rows[:, 0] == 0)  # filter type "none" on every row
    return rows[:, 1:].reshape(h, w, 3)


def test_png_puts_low_y_at_the_bottom(tmp_path):
    values = np.array([[0.0, 0.0], [1.0, 1.0]])  # row 0 (low y) low, row 1 high
    heatmap_png(tmp_path / "h.png", values, 0.0, 1.0, cell_px=3)
    img = _read_png(tmp_path / "h.png")
    assert img.shape == (6, 6, 3)
    np.testing.assert_array_equal(img[-1, 0], viridis(0.0, 0, 1))  # bottom: low value
    np.testing.assert_array_equal(img[0, 0], viridis(1.0, 0, 1))  # top: high value
    assert tuple(viridis(1.0, 0, 1)) == (253, 231, 37)  # viridis' yellow end
