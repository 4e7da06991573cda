"""The actor's numpy replay of the policy (trainer/actor.py) against the torch policy the learner
trains: its log-probs feed Retrace's ratios π/b, so a replay that drifts biases every trace.

The replay runs in float64 (np.tanh where the torch layers use 2·sigmoid(2x) − 1), the learner's
policy in float32. The replay is checked to be *the same function* against the torch policy cast
to float64 (any difference in layers, their order or the tanh would show far above 1e-9), and
against the float32 policy with a tolerance derived from float32 rounding and σ: the log-prob's
sensitivity to a rounding δ of μ is |ε|·δ/σ, so near σ's floor (1e-4) the float32 policy itself is
no more precise than ~1e-3 (the cause of an earlier flaky tolerance of 1e-3).

Every random draw comes from a generator of the test's own, so no test order changes them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from trainer.actor import Actor
from trainer.config import TrainConfig

EPS32 = float(np.finfo(np.float32).eps)
# A bound on float32 rounding through the policy's few layers, in units of eps32 times the
# magnitude of the sums that made each output (the γ_n·|W||h| forward-error bound, which for sums
# of 32 terms of mixed sign is loose: over 160 random policies the observed error reached at most
# 1.3 such units, so 8 leaves a margin of 6 and still fails a replay that is off by more).
ROUNDING_UNITS = 8


def _actor_with_std(target_std: float, seed: int) -> tuple[Actor, np.ndarray]:
    """An actor whose policy has random weights of its own generator and σ ≈ ``target_std``."""
    actor = Actor(TrainConfig(policy_hidden=(32, 32), critic_hidden=(32, 32)), seed=seed)
    policy = actor.policy.policy
    gen = torch.Generator().manual_seed(seed)
    p = policy
    with torch.no_grad():
        for layer in p.torso:
            if isinstance(layer, torch.nn.Linear):  # PyTorch's default init scale, 1/√fan_in
                fan_in = layer.weight.shape[1]
                layer.weight.copy_(torch.randn(layer.weight.shape, generator=gen) / fan_in**0.5)
                layer.bias.copy_(torch.randn(layer.bias.shape, generator=gen) * 0.1)
        p.mean.weight.copy_(torch.randn(p.mean.weight.shape, generator=gen) * 0.3)
        p.mean.bias.copy_(torch.randn(p.mean.bias.shape, generator=gen) * 0.1)
        # σ = min + (max − min)·sigmoid(W h + b): small W and b = logit(fraction) put σ near target
        p.std.weight.copy_(torch.randn(p.std.weight.shape, generator=gen) * 0.02)
        frac = (target_std - p.min_std) / (p.max_std - p.min_std)
        p.std.bias.fill_(math.log(frac / (1 - frac)))
    actor.policy.load(policy.state_dict())
    obs = np.random.default_rng(seed).standard_normal(actor.env.obs_size).astype(np.float32)
    return actor, obs


def _rounding_tolerances(actor: Actor, obs: np.ndarray, action: np.ndarray) -> tuple[float, float]:
    """How far float32 rounding alone can move log N(a; μ, σ²): (of the stored action, of the
    float32 policy's forward).

    To first order, Δlog p = Σ ε·(δa − δμ)/σ − (1 + ε²)·δσ/σ, with ε = (a − μ)/σ, δa the rounding of
    the stored float32 action (the actor's log-prob is of the action before rounding) and δμ, δσ
    the rounding of the heads' outputs, each at most ROUNDING_UNITS·eps32 times the magnitude of
    the sum that made it.
    """
    p = actor.policy.policy.double()
    try:
        with torch.no_grad():
            x = torch.from_numpy(obs).double()
            h, (mean, std) = p.torso(x), p(x)
            size_mean = p.mean.weight.abs() @ h.abs() + p.mean.bias.abs()
            size_pre_std = p.std.weight.abs() @ h.abs() + p.std.bias.abs()
            s = (std - p.min_std) / (p.max_std - p.min_std)
            d_std = ROUNDING_UNITS * EPS32 * size_pre_std * (p.max_std - p.min_std) * s * (1 - s)
            d_mean = ROUNDING_UNITS * EPS32 * size_mean
            a = torch.from_numpy(action).double()
            eps = (a - mean) / std
            of_action = (eps.abs() * EPS32 * a.abs() / std).sum()
            of_forward = (eps.abs() * d_mean / std + (1 + eps**2) * d_std / std).sum()
            # plus the float32 arithmetic of log_prob itself, relative to the terms it adds up
            logp = torch.distributions.Normal(mean, std).log_prob(a).sum()
            of_forward += ROUNDING_UNITS * EPS32 * (1 + logp.abs() + eps.pow(2).sum())
        return float(of_action), float(of_forward)
    finally:
        p.float()


def _torch_logp(actor: Actor, obs: np.ndarray, action: np.ndarray, dtype: torch.dtype) -> float:
    p = actor.policy.policy.to(dtype)
    try:
        with torch.no_grad():
            mean, std = p(torch.from_numpy(obs).to(dtype)[None])
            a = torch.from_numpy(action).to(dtype)[None]
            return torch.distributions.Normal(mean, std).log_prob(a).sum().item()
    finally:
        p.float()


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("target_std", [0.05, 0.2, 0.6])
def test_acting_policy_is_the_torch_policy_in_the_range_training_produces(seed, target_std):
    actor, obs = _actor_with_std(target_std, seed)
    action, logp = actor.policy.act(obs, actor.env.goal)
    _, std = actor.policy.policy(torch.from_numpy(obs)[None])
    assert 0.5 * target_std < std.min().item() <= std.max().item() < 2 * target_std

    # the same function: the torch policy in float64 agrees up to the stored action's rounding
    of_action, of_forward = _rounding_tolerances(actor, obs, action)
    assert logp == pytest.approx(
        _torch_logp(actor, obs, action, torch.float64), abs=of_action + 1e-9
    )
    # the learner's float32 policy agrees within its own rounding, which is small at this σ
    assert of_action + of_forward < 5e-4
    float32_logp = _torch_logp(actor, obs, action, torch.float32)
    assert logp == pytest.approx(float32_logp, abs=of_action + of_forward)

    greedy, _ = actor.policy.act(obs, actor.env.goal, sample=False)
    mean, _ = actor.policy.policy(torch.from_numpy(obs)[None])
    np.testing.assert_allclose(greedy, mean[0].numpy(), rtol=0, atol=1e-5)


@pytest.mark.parametrize("seed", range(8))
def test_acting_policy_near_the_std_floor_agrees_within_float32_rounding(seed):
    # σ = 3e-4, three times its 1e-4 floor: a rounding of μ by 1e-7 moves log p by ~|ε|·3e-4
    actor, obs = _actor_with_std(3e-4, seed)
    action, logp = actor.policy.act(obs, actor.env.goal)
    _, std = actor.policy.policy(torch.from_numpy(obs)[None])
    assert std.max().item() < 1e-3

    of_action, of_forward = _rounding_tolerances(actor, obs, action)
    assert logp == pytest.approx(
        _torch_logp(actor, obs, action, torch.float64), abs=of_action + 1e-9
    )
    float32_logp = _torch_logp(actor, obs, action, torch.float32)
    assert logp == pytest.approx(float32_logp, abs=of_action + of_forward)


def test_acting_policy_draws_do_not_depend_on_the_global_generators():
    # What an earlier test consumed from torch's or numpy's global generator changes nothing here.
    torch.manual_seed(12345)
    np.random.seed(12345)
    first = _actor_with_std(0.2, seed=3)[0].policy.act(*_obs_and_goal(3))
    torch.rand(1000)
    np.random.rand(1000)
    second = _actor_with_std(0.2, seed=3)[0].policy.act(*_obs_and_goal(3))
    np.testing.assert_array_equal(first[0], second[0])
    assert first[1] == second[1]


def _obs_and_goal(seed: int) -> tuple[np.ndarray, np.ndarray]:
    actor, obs = _actor_with_std(0.2, seed)
    return obs, actor.env.goal
