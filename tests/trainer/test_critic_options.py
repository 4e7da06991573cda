"""Critic options of issue 14: cost heads that learn Q_c / cost_scale, λ' without wind-up past
its clamp, and λ' on its own learning rate."""

from __future__ import annotations

import pytest
import torch

from trainer import losses
from trainer.actor import Actor
from trainer.config import TrainConfig
from trainer.learner import Learner
from trainer.methods import get_method
from trainer.networks import Critic
from trainer.replay import SequenceReplay


def test_scaled_cost_heads_read_in_the_costs_units():
    torch.manual_seed(0)
    plain = Critic(3, 1, (8, 8), n_costs=2, lambda_init=1.0)
    scaled = Critic(3, 1, (8, 8), n_costs=2, lambda_init=1.0, cost_scale=10.0)
    scaled.load_state_dict(plain.state_dict())  # the scale is config, not a weight
    x, a = torch.randn(5, 3), torch.rand(5, 1) * 2 - 1
    torch.testing.assert_close(scaled.q(x, a), plain.q(x, a) * torch.tensor([1.0, 10.0, 10.0]))


def test_the_cost_loss_is_the_error_of_the_scaled_heads():
    # With cost_scale s the cost heads' error is that of Q_c/s against target/s: a cost in the
    # hundreds weighs in the loss like a reward of order one.
    cfg = TrainConfig(task="cartpole-swingup", method="constrained", bound=0.9, cost_scale=10.0,
                      cost_loss_weight=1.0, critic_hidden=(8, 8), policy_hidden=(8, 8))  # fmt: skip
    replay = SequenceReplay(10, 5, 0, 1, 1, streams=1, seed=0)
    learner = Learner(cfg, get_method(cfg), 5, 0, 1, 1, replay, torch.device("cpu"))
    q = torch.tensor([[50.0, 300.0]])
    target = torch.tensor([[52.0, 320.0]])
    loss = losses.critic_loss(q, target, learner.head_weights)
    torch.testing.assert_close(loss, torch.tensor((52.0 - 50.0) ** 2 + (32.0 - 30.0) ** 2))


def _raw_gradient(lam_raw: float, q_r: float, antiwindup: bool) -> float:
    raw = torch.tensor([lam_raw], requires_grad=True)
    lo, hi = losses.lambda_bounds(1e-3, -5.0)
    loss, _ = losses.lambda_loss(raw, torch.tensor([q_r]), 90.0, lo, hi, antiwindup)
    loss.backward()
    return float(raw.grad[0])


def test_a_raw_lambda_past_its_clamp_is_pulled_back_only_with_antiwindup():
    lo, hi = losses.lambda_bounds(1e-3, -5.0)
    # Violated bound (Q_r 80 < V̄_r 90) at λ'_raw = λ'_max + 5: the projection blocks the outward
    # step; nothing brings the raw value back without anti-wind-up.
    assert _raw_gradient(hi + 5.0, 80.0, antiwindup=False) == 0.0
    assert abs(_raw_gradient(hi + 5.0, 80.0, antiwindup=True) - 5.0) < 1e-5  # float32 λ'_max
    assert abs(_raw_gradient(lo - 2.0, 95.0, antiwindup=True) + 2.0) < 1e-5
    # Inside the box the anti-wind-up term is zero: Eq. 8's step alone.
    inside = torch.sigmoid(torch.tensor(1.0)).item() * (95.0 - 90.0)
    for flag in (False, True):
        assert abs(_raw_gradient(1.0, 95.0, flag) - inside) < 1e-5


def _learner_with_spread_lambda(**options) -> tuple[Learner, SequenceReplay]:
    cfg = TrainConfig(task="cartpole-swingup", method="constrained", bound=0.9,
                      critic_hidden=(16, 16), policy_hidden=(16, 16), batch_size=8, seq_len=3,
                      num_samples=4, **options)  # fmt: skip
    actor = Actor(cfg, seed=0)
    env = actor.env
    replay = SequenceReplay(1_000, env.obs_size, env.goal_size, env.action_size, env.n_costs)
    replay.add(actor.collect(100)[0])  # real cartpole transitions
    torch.manual_seed(0)
    args = (env.obs_size, env.goal_size, env.action_size, env.n_costs)
    learner = Learner(cfg, get_method(cfg), *args, replay, torch.device("cpu"))
    with torch.no_grad():  # λ'(s) below λ'_max, so that Eq. 8's gradient reaches its weights
        w = learner.critic.lam_head.weight
        w.copy_(torch.linspace(-0.5, 0.5, w.numel()).view_as(w))
        learner.critic.lam_head.bias.sub_(3.0)
    return learner, replay


def test_lambda_lr_steps_lambda_alone_at_its_own_rate():
    # The multiplier on a slower timescale than the Q heads: the same first update moves the Q
    # heads exactly as with one optimiser and λ''s own weights 1000× less (Adam's first step is
    # ±lr per weight).
    one, _ = _learner_with_spread_lambda()
    slow, _ = _learner_with_spread_lambda(lambda_lr=1e-6)
    assert one.lambda_opt is None
    assert {id(p) for p in slow.lambda_opt.params} == {
        id(p) for p in slow.critic.lambda_parameters()
    }
    assert not {id(p) for p in slow.critic_opt.params} & {id(p) for p in slow.lambda_opt.params}
    before = {k: v.clone() for k, v in one.critic.state_dict().items()}
    batch = {k: torch.from_numpy(v.copy()) for k, v in one.replay.sample(8, 3).items()}
    for L in (one, slow):
        L._batch = lambda b=batch: b
        torch.manual_seed(1)
        L.step()
    after_one, after_slow = one.critic.state_dict(), slow.critic.state_dict()
    for name in ("q_heads.weight", "state_in.weight", "q_torso.0.weight"):
        torch.testing.assert_close(after_slow[name], after_one[name])
    moved_one = (after_one["lam_head.weight"] - before["lam_head.weight"]).abs().max()
    moved_slow = (after_slow["lam_head.weight"] - before["lam_head.weight"]).abs().max()
    assert moved_one > 5e-4 and moved_slow < 2e-6


def test_a_checkpoint_resumes_only_with_the_same_lambda_optimiser():
    slow, _ = _learner_with_spread_lambda(lambda_lr=1e-5)
    slow.step()
    state = slow.state_dict()
    again, _ = _learner_with_spread_lambda(lambda_lr=1e-5)
    again.load_state_dict(state)
    torch.testing.assert_close(again.lambda_opt.state_dict()["state"][0]["exp_avg"],
                               state["lambda_opt"]["state"][0]["exp_avg"])  # fmt: skip
    one, _ = _learner_with_spread_lambda()
    with pytest.raises(ValueError, match="lambda_lr"):
        one.load_state_dict(state)
