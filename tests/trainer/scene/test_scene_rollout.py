"""The recorded-rollout .npz format (trainer/scene/rollout.py): what is saved loads back, a
file with only qpos replays, and a malformed file is refused with a message naming the fault."""

from __future__ import annotations

import numpy as np
import pytest

from trainer.scene.rollout import SERIES, Rollout, RolloutError, load_rollout, save_rollout


def _rollout(n: int = 4) -> Rollout:
    rng = np.random.default_rng(0)
    series = {k: rng.normal(size=n) for k in SERIES}
    extras = {"q_c": rng.normal(size=(n, 2)), "cost_names": np.array(["a", "b"])}
    return Rollout(rng.normal(size=(n, 3)), rng.normal(size=(n, 2)), np.arange(n) * 0.1, series,
                   "cartpole-swingup", extras)  # fmt: skip


def test_everything_saved_loads_back(tmp_path):
    r = _rollout()
    save_rollout(tmp_path / "r.npz", r)
    back = load_rollout(tmp_path / "r.npz")
    assert len(back) == 4 and back.task == "cartpole-swingup"
    for key in ("qpos", "qvel", "time"):
        np.testing.assert_array_equal(getattr(back, key), getattr(r, key))
    for key in SERIES:
        np.testing.assert_array_equal(back.series[key], r.series[key])
    np.testing.assert_array_equal(back.extras["q_c"], r.extras["q_c"])
    assert list(back.extras["cost_names"]) == ["a", "b"]


def test_only_qpos_is_required(tmp_path):
    np.savez(tmp_path / "q.npz", qpos=np.zeros((5, 3)))
    r = load_rollout(tmp_path / "q.npz", control_timestep=0.02)
    np.testing.assert_allclose(r.time, np.arange(5) * 0.02)
    assert r.qvel.shape == (5, 0) and r.task is None
    assert all(np.isnan(r.series[k]).all() for k in SERIES)


@pytest.mark.parametrize(
    "arrays, message",
    [
        ({"qvel": np.zeros((3, 2))}, "needs a non-empty 2-D array 'qpos'"),
        ({"qpos": np.zeros((3, 2)), "reward": np.zeros(2)}, "'reward' has 2 rows, qpos has 3"),
    ],
)
def test_malformed_files_are_refused(tmp_path, arrays, message):
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(RolloutError, match=message):
        load_rollout(tmp_path / "bad.npz")
    with pytest.raises(RolloutError, match="does not exist"):
        load_rollout(tmp_path / "missing.npz")
