"""Two critic options of issue 14: cost heads that learn Q_c / cost_scale, and λ' without
wind-up past its clamp."""

from __future__ import annotations

import torch

from trainer import losses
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
