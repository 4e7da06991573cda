"""One Learner.step against a plain re-statement of Algorithm 1's update.

The learner fuses work for speed: the target critic's state part once for all sampled actions,
both E-steps in one call, one fit to the summed E-step weights, Gaussian log-probs written out,
no autograd for the target passes and one backward pass for the critic, policy and dual
losses. The reference below does each piece the plain way (torch.distributions, a critic call
per sampled action set, one backward and optimiser step per loss, in the paper's order), so
the two must move every parameter identically — also when the learner's losses go through
torch.compile (``compile="on"``), which fuses them into one graph.
"""

from __future__ import annotations

import copy
import os
import shutil

import numpy as np
import pytest
import torch
from torch.distributions import Normal

from trainer import losses
from trainer.actor import Actor
from trainer.config import TrainConfig
from trainer.learner import CompiledLosses, Learner
from trainer.methods import get_method
from trainer.replay import SequenceReplay

CFG = dict(
    task="cartpole-swingup", policy_hidden=(32, 32), critic_hidden=(32, 32), batch_size=8,
    seq_len=3, num_samples=6, device="cpu", retrace=True, cost_loss_weight=1.0,
)  # fmt: skip


def _clip_step(opt: torch.optim.Optimizer, params, clip: float) -> None:
    torch.nn.utils.clip_grad_norm_(params, clip)
    opt.step()


def reference_step(L: Learner, b: dict[str, torch.Tensor]) -> None:
    """Algorithm 1's update as the paper writes it (constrained method, fixed bound)."""
    cfg = L.cfg
    x = torch.cat([b["obs"], b["goal"]], -1)
    x_ext = torch.cat([x, torch.cat([b["next_obs"][-1:], b["goal"][-1:]], -1)], 0)
    v_bar = torch.full(x.shape[:-1], cfg.bound) / (1 - cfg.gamma)
    with torch.no_grad():
        mean_old, std_old = L.target_policy(x_ext)
        samples = mean_old + std_old * torch.randn((cfg.num_samples, *mean_old.shape))
        q_samples = L.target_critic.q(x_ext.expand(cfg.num_samples, *x_ext.shape), samples)
        v_ext = q_samples.mean(0)
        q_target = L.target_critic.q(x, b["action"])
        log_pi = Normal(mean_old[:-1], std_old[:-1]).log_prob(b["action"]).sum(-1)
        traces = (log_pi - b["logp"]).exp().clamp(max=1.0)
        rewards = torch.cat([b["reward"][..., None], b["costs"]], -1)
        discounts = (cfg.gamma * b["discount"])[..., None].expand_as(rewards)
        targets = losses.retrace_targets(rewards, discounts, v_ext[1:], q_target, traces[..., None])
    q = L.critic.q(x, b["action"])
    loss_lam, lam = losses.lambda_loss(
        L.critic.lambda_raw(x), v_ext[:-1, ..., 0], v_bar, L.lam_min, L.lam_max
    )
    L.critic_opt.zero_grad()
    (losses.critic_loss(q, targets) + cfg.beta * loss_lam).backward()
    _clip_step(L.critic_opt, L.critic.parameters(), cfg.grad_clip)

    q_old = q_samples[:, :-1]
    q_policy = losses.constrained_q(q_old[..., 0], q_old[..., 1:].sum(-1), v_bar, lam)
    a = samples[:, :-1].flatten(1, 2)
    w, dual = losses.e_step(q_policy.flatten(1), L.log_temperature, cfg.epsilon)
    w_pen, dual_pen = losses.e_step(
        losses.action_penalty(a), L.log_temperature_penalty, cfg.epsilon_penalty
    )
    mean, std = (t.flatten(0, 1) for t in L.policy(x))
    mu_old, sd_old = mean_old[:-1].flatten(0, 1), std_old[:-1].flatten(0, 1)

    def fit(weights, m, s):
        return (weights * Normal(m, s).log_prob(a).sum(-1)).sum(0).mean()

    total = sum(fit(ww, mean, sd_old) + fit(ww, mu_old, std) for ww in (w, w_pen))
    kl_mean, kl_cov = (k.mean() for k in losses.decoupled_kl(mu_old, sd_old, mean, std))
    loss_policy = -total + L.log_alpha_mean.exp() * kl_mean + L.log_alpha_cov.exp() * kl_cov
    L.policy_opt.zero_grad()
    loss_policy.backward()
    _clip_step(L.policy_opt, L.policy.parameters(), cfg.grad_clip)
    L.dual_opt.zero_grad()
    (dual + dual_pen).backward()
    L.dual_opt.step()
    with torch.no_grad():
        L.log_temperature.clamp_(-6.9, 6.9)
        L.log_temperature_penalty.clamp_(-6.9, 6.9)
    losses.kl_dual_step(L.log_alpha_mean, kl_mean, cfg.epsilon_mean, cfg.dual_lr)
    losses.kl_dual_step(L.log_alpha_cov, kl_cov, cfg.epsilon_cov, cfg.dual_lr)
    L.updates += 1


def _sgd(L: Learner) -> None:
    # Plain SGD on both sides: the test is about the gradients, and Adam would turn last-bit
    # differences of near-zero gradients into full-size steps.
    L.critic_opt = torch.optim.SGD(L.critic.parameters(), lr=1e-2)
    L.policy_opt = torch.optim.SGD(L.policy.parameters(), lr=1e-2)
    L.dual_opt = torch.optim.SGD([L.log_temperature, L.log_temperature_penalty], lr=1e-2)


def _state(L: Learner) -> dict[str, torch.Tensor]:
    out = {f"policy.{k}": v for k, v in L.policy.state_dict().items()}
    out.update({f"critic.{k}": v for k, v in L.critic.state_dict().items()})
    for name in ("log_temperature", "log_temperature_penalty", "log_alpha_mean", "log_alpha_cov"):
        out[name] = getattr(L, name).detach()
    return out


needs_cxx = pytest.mark.skipif(
    shutil.which(os.environ.get("CXX", "g++")) is None, reason="torch.compile needs a C++ compiler"
)


@pytest.mark.parametrize(
    "compiled", [False, pytest.param(True, marks=needs_cxx)], ids=["eager", "compiled"]
)
def test_learner_step_equals_the_plain_update(compiled: bool):
    steps = 3
    cfg = TrainConfig(**CFG)
    actor = Actor(cfg, seed=0)
    env = actor.env
    replay = SequenceReplay(10_000, env.obs_size, env.goal_size, env.action_size, env.n_costs)
    replay.add(actor.collect(400)[0])
    torch.manual_seed(0)
    args = (cfg, get_method(cfg), env.obs_size, env.goal_size, env.action_size, env.n_costs)
    fast = Learner(*args, replay, torch.device("cpu"))
    plain = copy.deepcopy(fast)
    eager = copy.deepcopy(fast)
    if compiled:  # what compile="on" does, after the copies (a compiled function is not copied)
        fast.compiled = fast._losses = CompiledLosses(fast._losses)
    # give the policy a non-trivial std head so that σ's fit is exercised too
    with torch.no_grad():
        for L in (fast, plain, eager):
            L.policy.std.weight.copy_(
                torch.linspace(-0.5, 0.5, L.policy.std.weight.numel()).view_as(L.policy.std.weight)
            )
    for L in (fast, plain, eager):
        _sgd(L)
    before = {k: v.clone() for k, v in _state(fast).items()}
    rng = np.random.default_rng(1)
    for k in range(steps):
        replay.rng = np.random.default_rng(rng.integers(1 << 30))
        batch = {k2: torch.from_numpy(v.copy()) for k2, v in replay.sample(8, 3).items()}
        fast._batch = eager._batch = lambda b=batch: b  # the same sequences for all
        torch.manual_seed(100 + k)
        with torch._dynamo.config.patch(error_on_recompile=True):  # one trace serves every update
            metrics = fast.step(with_metrics=k == steps - 1)
        torch.manual_seed(100 + k)
        reference_step(plain, batch)
        torch.manual_seed(100 + k)
        eager_metrics = eager.step(with_metrics=k == steps - 1)
    assert metrics["learner/updates"] == steps
    if compiled:
        assert fast.compiled.active  # it ran compiled, not through the eager fallback
        assert fast.compiled.failure is None
    # every logged metric (duals before their step, λ statistics, KLs…) as the eager learner's
    assert metrics.keys() == eager_metrics.keys()
    for key, value in metrics.items():
        assert value == pytest.approx(eager_metrics[key], rel=1e-4, abs=1e-5), key
    moved = 0
    for name, value in _state(fast).items():
        # atol 1e-5: float32 sums differ in the last bits with the thread count; every value
        # here moves by ≥ 1e-3 per update, so a real difference still shows
        torch.testing.assert_close(value, _state(plain)[name], rtol=1e-5, atol=1e-5, msg=name)
        moved += int(not torch.equal(value, before[name]))
    assert moved > 20  # the comparison is not between untouched networks


def test_replay_rows_hold_every_field_of_the_transition():
    # One float32 row per transition, all fields side by side: each sampled field must be the
    # one stored, in time order inside an episode.
    from trainer.replay import Transitions

    n = 50
    t = np.arange(n, dtype=np.float32)
    tr = Transitions(
        obs=np.stack([t, -t], 1), goal=np.zeros((n, 0), np.float32), action=(t * 2)[:, None],
        logp=t + 0.5, reward=t * 3, costs=np.stack([t * 4, t * 5], 1),
        discount=np.ones(n, np.float32), next_obs=np.stack([t + 1, -t - 1], 1),
        episode=(np.arange(n) // 20).astype(np.int64),
    )  # fmt: skip
    replay = SequenceReplay(1000, obs_size=2, goal_size=0, action_size=1, n_costs=2, streams=1)
    replay.add(tr)
    b = replay.sample(16, 4)
    assert b["obs"].shape == (4, 16, 2) and b["costs"].shape == (4, 16, 2)
    assert b["reward"].shape == (4, 16) and b["goal"].shape == (4, 16, 0)
    step = b["obs"][..., 0]
    np.testing.assert_array_equal(b["obs"][..., 1], -step)
    np.testing.assert_array_equal(b["action"][..., 0], 2 * step)
    np.testing.assert_array_equal(b["logp"], step + 0.5)
    np.testing.assert_array_equal(b["reward"], 3 * step)
    np.testing.assert_array_equal(b["costs"], np.stack([4 * step, 5 * step], -1))
    np.testing.assert_array_equal(b["next_obs"][:-1], b["obs"][1:])  # consecutive steps
    assert len({tuple(e) for e in (step // 20).T.tolist()} - {(k,) * 4 for k in range(3)}) == 0


def test_compiled_losses_fall_back_to_eager_when_compiling_fails():
    # fullgraph=True cannot trace a branch on a tensor's value: compiling raises, and the
    # wrapper must return the eager result, record why, and report it once.
    def losses_fn(x: torch.Tensor) -> torch.Tensor:
        return x * 2 if x.sum().item() > 0 else x - 1

    reasons: list[str] = []
    fn = CompiledLosses(losses_fn, on_fail=reasons.append)
    x = torch.ones(3)
    torch.testing.assert_close(fn(x), x * 2)
    assert not fn.active and fn.failure is not None and "\n" not in fn.failure
    assert reasons == [fn.failure]
    torch.testing.assert_close(fn(-x), -x - 1)  # eager from then on, no second report
    assert len(reasons) == 1
