"""λ(s) heatmap grids: the swept inputs land where the task spec says, and the PNG has y up."""

from __future__ import annotations

import math
import struct
import zlib

import numpy as np

from trainer.recording.heatmap import grid_inputs, heatmap_png, viridis
from trainer.task_specs import get_spec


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


def test_cartpole_grid_sweeps_angle_as_cos_sin_and_velocity():
    dims = get_spec("cartpole-swingup").heatmap
    ref = np.arange(5, dtype=np.float32) + 10  # recognisable reference values
    obs, goal = grid_inputs(dims, ref, np.zeros(0, np.float32), (5, 3))
    assert obs.shape == (15, 5) and goal.shape == (15, 0)
    theta = np.tile(np.linspace(-math.pi, math.pi, 5), 3)
    np.testing.assert_allclose(obs[:, 1], np.cos(theta), atol=1e-6)
    np.testing.assert_allclose(obs[:, 2], np.sin(theta), atol=1e-6)
    np.testing.assert_allclose(obs[:, 4], np.repeat([-10.0, 0.0, 10.0], 5))  # row 0 = low y
    np.testing.assert_array_equal(obs[:, [0, 3]], np.tile(ref[[0, 3]], (15, 1)))  # held


def test_cheetah_grid_sweeps_the_goal():
    dims = get_spec("cheetah-velocity").heatmap
    obs, goal = grid_inputs(dims, np.zeros(17, np.float32), np.array([0.3], np.float32), (4, 2))
    np.testing.assert_allclose(goal[:, 0], np.repeat([0.0, 1.0], 4))
    np.testing.assert_allclose(obs[:4, 8], np.linspace(-0.5, 2.0, 4), rtol=1e-6)


def test_png_puts_low_y_at_the_bottom(tmp_path):
    values = np.array([[0.0, 0.0], [1.0, 1.0]])  # row 0 (low y) low, row 1 high
    heatmap_png(tmp_path / "h.png", values, 0.0, 1.0, cell_px=3)
    img = _read_png(tmp_path / "h.png")
    assert img.shape == (6, 6, 3)
    np.testing.assert_array_equal(img[-1, 0], viridis(0.0, 0, 1))  # bottom: low value
    np.testing.assert_array_equal(img[0, 0], viridis(1.0, 0, 1))  # top: high value
    assert tuple(viridis(1.0, 0, 1)) == (253, 231, 37)  # viridis' yellow end
