"""λ(s) heatmap grids (trainer/scene/heatmap.py, colormap.py): the swept inputs land where the
task spec says, the marker's coordinate inverts them, and the image has y up."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trainer.scene.colormap import NAN_GREY, viridis
from trainer.scene.heatmap import axis_value, grid_inputs, heatmap_image
from trainer.task_specs import get_spec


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


@pytest.mark.parametrize("task", ["cartpole-swingup", "cheetah-velocity"])
def test_the_marker_sits_on_the_grid_cell_it_came_from(task):
    dims = get_spec(task).heatmap
    n_obs = 5 if task == "cartpole-swingup" else 17
    obs, goal = grid_inputs(dims, np.zeros(n_obs, np.float32), np.zeros(1, np.float32), (4, 3))
    xs, ys = dims[0].grid(4), dims[1].grid(3)
    for row in (0, 5, 11):
        i, j = divmod(row, 4)
        assert axis_value(dims[0], obs[row], goal[row]) == pytest.approx(xs[j], abs=1e-5)
        assert axis_value(dims[1], obs[row], goal[row]) == pytest.approx(ys[i], abs=1e-5)


def test_a_fixed_target_run_sweeps_axes_of_its_own():
    cheetah = get_spec("cheetah-velocity")
    assert cheetah.heatmap_axes(conditional=True) == cheetah.heatmap  # measured velocity × z
    fixed = cheetah.heatmap_axes(conditional=False)  # no goal z to sweep: velocity × pitch
    assert fixed is not None and all(d.kind != "goal" for d in fixed)
    obs, goal = grid_inputs(fixed, np.zeros(17, np.float32), np.zeros(0, np.float32), (3, 2))
    assert goal.shape == (6, 0)
    np.testing.assert_allclose(obs[:3, 8], np.linspace(-0.5, 3.5, 3), rtol=1e-6)  # ẋ of torso
    np.testing.assert_allclose(obs[:, 1], np.repeat([-1.0, 1.0], 3))  # rooty, row 0 = low y
    cartpole = get_spec("cartpole-swingup")
    assert cartpole.heatmap_axes(conditional=False) == cartpole.heatmap


def test_image_puts_low_y_at_the_bottom_and_nan_in_grey():
    values = np.array([[0.0, np.nan], [1.0, 1.0]])  # row 0 = lowest y
    img = heatmap_image(values, 0.0, 1.0, cell_px=2)
    assert img.shape == (4, 4, 3) and img.dtype == np.uint8
    np.testing.assert_array_equal(img[-1, 0], viridis(0.0, 0, 1))  # bottom left: row 0's low
    np.testing.assert_array_equal(img[0, 0], viridis(1.0, 0, 1))  # top: row 1's high
    assert np.all(img[-1, -1] == NAN_GREY)
    assert tuple(viridis(0.0, 0, 1)) == (68, 1, 84)  # viridis' purple end
    # clipped outside the range
    np.testing.assert_array_equal(viridis(np.array([-5.0, 7.0]), 0, 1), viridis([0.0, 1.0], 0, 1))
