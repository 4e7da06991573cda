"""The critic probe both viewers ask (trainer/scene/probe.py): λ' clamped to the learner's
[λ'_min, λ'_max], λ = exp(λ'), Q_r − V̄_r against the bound, heatmap grids that agree with the
single-state queries, and no heatmap where the run cannot have one."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from trainer.config import TrainConfig
from trainer.losses import lambda_bounds
from trainer.methods import get_method
from trainer.networks import Critic
from trainer.scene.heatmap import grid_inputs
from trainer.scene.probe import CriticProbe

SMALL = dict(policy_hidden=(16, 16), critic_hidden=(16, 16))
OBS = {"cartpole-swingup": 5, "cheetah-velocity": 17}
ACTIONS = {"cartpole-swingup": 1, "cheetah-velocity": 6}


def _probe(task: str = "cartpole-swingup", lam: float | None = None, **kw) -> CriticProbe:
    """A probe on a fresh critic; with `lam`, the λ head reads λ' = lam everywhere."""
    cfg = TrainConfig(task=task, **SMALL, **kw)
    goal = 1 if cfg.conditional else 0
    method = get_method(cfg)
    _, lam_max = lambda_bounds(cfg.lambda_epsilon, cfg.lambda_min)
    critic = Critic(OBS[task] + goal, ACTIONS[task], cfg.critic_hidden, 1, lam_max,
                    method.global_lambda)  # fmt: skip
    if lam is not None:
        with torch.no_grad():
            critic.lam_head.weight.zero_()
            critic.lam_head.bias.fill_(lam)
    return CriticProbe(critic, cfg, method)


def _states(n: int, task: str = "cartpole-swingup", goal: int = 0):
    rng = np.random.default_rng(0)
    return rng.normal(size=(n, OBS[task])).astype(np.float32), np.full((n, goal), 0.5, np.float32)


@pytest.mark.parametrize("lam", [100.0, -100.0])
def test_lambda_is_clamped_to_the_learners_bounds(lam):
    probe = _probe(lam=lam, method="constrained", bound=0.9)
    lo, hi = lambda_bounds(probe.cfg.lambda_epsilon, probe.cfg.lambda_min)
    assert (probe.lam_min, probe.lam_max) == (lo, hi)
    obs, goal = _states(6)
    raw = probe.lambdas(obs, goal)
    np.testing.assert_allclose(raw, np.full(6, hi if lam > 0 else lo), rtol=1e-6)
    np.testing.assert_allclose(probe.lam(obs, goal), np.exp(raw), rtol=1e-6)
    # one state: a scalar, as the live viewer asks for the current state
    assert np.shape(probe.lam(obs[0], goal[0])) == () and float(probe.lam(obs[0], goal[0])) > 0


def test_a_method_without_lambda_reads_nan_and_has_no_heatmap():
    probe = _probe(method="fixed-penalty", alpha=1e-3)
    obs, goal = _states(4)
    assert probe.lambdas(obs, goal) is None and np.isnan(probe.lam(obs, goal)).all()
    assert "lambda" not in probe.episode(obs, goal, np.zeros((4, 1), np.float32))
    assert not probe.heatmap_available and probe.lambda_grid(obs[0], goal[0], (3, 3)) is None


def test_episode_margin_is_q_r_minus_the_value_bound():
    probe = _probe(method="constrained", bound=0.9)
    obs, goal = _states(5)
    out = probe.episode(obs, goal, np.zeros((5, 1), np.float32))
    assert out["q_c"].shape == (5, 1) and out["lambda"].shape == (5,)
    np.testing.assert_allclose(out["v_bar"], 0.9 / (1 - probe.cfg.gamma))  # r̄/(1−γ), Sec. III-A
    np.testing.assert_allclose(out["margin"], out["q_r"] - out["v_bar"], rtol=1e-6)


def test_conditional_value_bound_is_z_over_one_minus_gamma():
    probe = _probe("cheetah-velocity", method="constrained", target_range=(0.0, 1.0))
    goal = np.array([[0.2], [0.8]], np.float32)
    np.testing.assert_allclose(probe.value_bound(goal), goal[:, 0] / (1 - probe.cfg.gamma))


def test_grid_agrees_with_the_states_it_sweeps():
    probe = _probe(method="constrained", bound=0.9)
    # A fresh λ head reads λ'_max everywhere (Sec. III-B); spread it inside the bounds so the
    # grid has something to agree on.
    torch.manual_seed(0)
    with torch.no_grad():
        torch.nn.init.normal_(probe.critic.lam_head.weight)
        probe.critic.lam_head.bias.fill_((probe.lam_min + probe.lam_max) / 2)
    obs, goal = _states(1)
    grid = probe.lambda_grid(obs[0], goal[0], (4, 3))
    assert grid.shape == (3, 4)  # [ny, nx]
    g_obs, g_goal = grid_inputs(probe.cfg.spec.heatmap, obs[0], goal[0], (4, 3))
    np.testing.assert_allclose(grid.ravel(), probe.lambdas(g_obs, g_goal), rtol=1e-6)
    assert np.ptp(grid) > 0  # λ' varies over the swept states


def test_a_fixed_target_run_sweeps_velocity_and_pitch_instead_of_the_goal():
    """cheetah-velocity's heatmap has the target z as an axis: a fixed-target run (no z
    observed) sweeps the task's fixed-target axes instead (issue 16)."""
    fixed = _probe("cheetah-velocity", method="constrained")
    obs, goal = _states(1, "cheetah-velocity")
    assert fixed.heatmap_available and goal.shape[1] == 0
    grid = fixed.lambda_grid(obs[0], goal[0], (3, 4))
    assert grid.shape == (4, 3) and np.all(np.isfinite(grid))
    cond = _probe("cheetah-velocity", method="constrained", target_range=(0.0, 1.0))
    obs, goal = _states(1, "cheetah-velocity", goal=1)
    assert cond.heatmap_available and cond.lambda_grid(obs[0], goal[0], (3, 2)).shape == (2, 3)
