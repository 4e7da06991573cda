"""The paper's maths, each against a small independent computation (issue 3's unit tests).

The random inputs come from torch's global generator, which tests/conftest.py seeds from each
test's id before it runs: the same inputs in any test order."""

from __future__ import annotations

import math

import pytest
import torch

from trainer import losses, networks
from trainer.networks import Critic

GAMMA = 0.9


def _retrace_by_definition(r, disc, v_next, q_t, c):
    """Eq. 7 written as the truncated double sum, one t at a time (no recursion)."""
    steps = len(r)
    out = []
    for t in range(steps):
        total = q_t[t]
        for j in range(t, steps):
            weight = 1.0
            for k in range(t + 1, j + 1):
                weight *= disc[k - 1] * c[k]  # γ^{j−t} with terminals, Π c_k
            delta = r[j] + disc[j] * v_next[j] - q_t[j]
            total = total + weight * delta
        out.append(total)
    return torch.stack(out)


def _seq(steps=5, batch=3):
    r = torch.randn(steps, batch)
    disc = torch.full((steps, batch), GAMMA)
    v_next = torch.randn(steps, batch)
    q_t = torch.randn(steps, batch)
    return r, disc, v_next, q_t


def test_retrace_matches_eq7_double_sum():
    r, disc, v_next, q_t = _seq()
    disc[2, 1] = 0.0  # a terminal inside one sequence
    c = torch.rand(5, 3)
    got = losses.retrace_targets(r, disc, v_next, q_t, c)
    torch.testing.assert_close(got, _retrace_by_definition(r, disc, v_next, q_t, c))


def test_retrace_with_full_traces_is_the_n_step_return():
    # With c = 1 and an action-independent Q' (so Q'(s_t, a_t) = V(s_t)), the corrections
    # telescope and Q^ret_t = Σ_k γ^k r_{t+k} + γ^{T−t} V(s_T).
    r, disc, v_next, _ = _seq()
    q_t = torch.cat([torch.randn(1, 3), v_next[:-1]])  # Q'(s_{t}, a_t) = V(s_t) for t ≥ 1
    got = losses.retrace_targets(r, disc, v_next, q_t, torch.ones(5, 3))
    steps = r.shape[0]
    for t in range(steps):
        n_step = (
            sum(GAMMA**k * r[t + k] for k in range(steps - t)) + GAMMA ** (steps - t) * v_next[-1]
        )
        torch.testing.assert_close(got[t], n_step)


def test_retrace_without_traces_is_one_step_td():
    r, disc, v_next, q_t = _seq()
    got = losses.retrace_targets(r, disc, v_next, q_t, torch.zeros(5, 3))
    torch.testing.assert_close(got, r + GAMMA * v_next)


def test_e_step_weights_are_softmax_of_q_over_temperature():
    q = torch.randn(8, 4) * 3
    log_t = torch.tensor(math.log(0.7), requires_grad=True)
    weights, _ = losses.e_step(q, log_t, epsilon=0.1)
    for b in range(4):
        e = [math.exp(q[i, b].item() / 0.7) for i in range(8)]
        expected = torch.tensor([v / sum(e) for v in e])
        torch.testing.assert_close(weights[:, b], expected)


@pytest.mark.parametrize("temperature", [0.05, 0.5, 5.0, 50.0])
def test_temperature_dual_gradient_sign(temperature):
    # dg/dη = ε − KL(q ‖ uniform): η must grow (negative gradient) while the weights are further
    # from uniform than ε allows, and shrink otherwise.
    q = torch.randn(10, 6) * 2
    eps = 0.1
    log_t = torch.tensor(math.log(temperature), requires_grad=True)
    weights, dual = losses.e_step(q, log_t, eps)
    dual.backward()
    n = q.shape[0]
    kl = (weights * torch.log(weights * n)).sum(0).mean().item()
    assert log_t.grad is not None
    assert math.copysign(1.0, log_t.grad.item()) == math.copysign(1.0, eps - kl)


def test_m_step_kls_are_decoupled():
    mean_old, std_old = torch.randn(5, 3), torch.rand(5, 3) + 0.2
    new_mean, new_std = mean_old + torch.randn(5, 3), std_old * (1 + torch.rand(5, 3))
    kl_mean, kl_cov = losses.decoupled_kl(mean_old, std_old, mean_old, new_std)
    assert torch.all(kl_mean == 0) and torch.all(kl_cov > 0)
    kl_mean, kl_cov = losses.decoupled_kl(mean_old, std_old, new_mean, std_old)
    assert torch.all(kl_cov.abs() < 1e-6) and torch.all(kl_mean > 0)
    # The two parts add up to torch's own KL(π_old ‖ π) when only one of them changes.
    for mean, std in ((mean_old, new_std), (new_mean, std_old)):
        full = torch.distributions.kl_divergence(
            torch.distributions.Normal(mean_old, std_old), torch.distributions.Normal(mean, std)
        ).sum(-1)
        torch.testing.assert_close(sum(losses.decoupled_kl(mean_old, std_old, mean, std)), full)


def _train_lambda(q_r: float, v_bar: float, steps: int):
    lam_min, lam_max = losses.lambda_bounds(1e-3, -3.0)
    critic = Critic(3, 1, (16, 16), n_costs=1, lambda_init=lam_max)
    opt = torch.optim.Adam(critic.parameters(), lr=1e-2)
    x = torch.randn(32, 3)
    start = critic.lambda_raw(x).detach().clone()
    trace = []
    for _ in range(steps):
        loss, lam = losses.lambda_loss(
            critic.lambda_raw(x), torch.full((32,), q_r), v_bar, lam_min, lam_max
        )
        opt.zero_grad()
        loss.backward()
        opt.step()
        trace.append(lam.mean().item())
    clamped = critic.lambda_raw(x).detach().clamp(lam_min, lam_max)
    return start, trace, clamped, (lam_min, lam_max)


def test_lambda_starts_at_max_and_falls_when_the_bound_holds():
    start, trace, lam, (lo, hi) = _train_lambda(q_r=95.0, v_bar=90.0, steps=300)
    assert (lo, hi) == (-3.0, pytest.approx(math.log(999.0)))
    assert 1 / (math.exp(hi) + 1) == pytest.approx(1e-3)  # (exp(λ'_max) + 1)⁻¹ = ε
    torch.testing.assert_close(start, torch.full_like(start, hi))
    assert trace[-1] < trace[0] - 1.0
    assert torch.all(lam >= lo) and torch.all(lam <= hi)
    assert lam.mean().item() == pytest.approx(lo, abs=1e-6)  # pushed to and held at λ'_min


def test_lambda_rises_when_the_bound_is_violated():
    # Start from the bottom: satisfied first, then violated.
    lam_min, lam_max = losses.lambda_bounds(1e-3, -3.0)
    critic = Critic(3, 1, (16, 16), n_costs=1, lambda_init=lam_min)
    opt = torch.optim.Adam(critic.parameters(), lr=1e-2)
    x = torch.randn(32, 3)
    values = []
    for _ in range(300):
        loss, lam = losses.lambda_loss(
            critic.lambda_raw(x), torch.full((32,), 50.0), 90.0, lam_min, lam_max
        )
        opt.zero_grad()
        loss.backward()
        opt.step()
        values.append(lam)
    assert values[-1].mean() > values[0].mean() + 1.0
    assert all(torch.all((v >= lam_min) & (v <= lam_max)) for v in values)
    assert values[-1].mean().item() == pytest.approx(lam_max, abs=1e-6)


def test_constrained_q_is_bounded_by_its_two_terms():
    q_r, q_c = torch.randn(1000) * 50, torch.rand(1000) * 30
    v_bar = 10.0
    lam = torch.linspace(-20, 20, 1000)
    q = losses.constrained_q(q_r, q_c, v_bar, lam)
    bound = torch.maximum((q_r - v_bar).abs(), q_c.abs())
    assert torch.all(q.abs() <= bound + 1e-5)
    # and it is the paper's fraction where that can be evaluated without overflow
    e = torch.exp(lam)
    torch.testing.assert_close(q, (e * (q_r - v_bar) - q_c) / (e + 1))


# ---- the learner's fused forms equal the plain ones (numerically delicate rewrites) ---------


def test_gaussian_log_prob_matches_torch_distributions():
    x, mean, std = torch.randn(20, 7, 3) * 2, torch.randn(7, 3), torch.rand(7, 3) * 2 + 1e-3
    expected = torch.distributions.Normal(mean, std).log_prob(x).sum(-1)
    torch.testing.assert_close(losses.gaussian_log_prob(x, mean, std), expected)


def test_stacked_e_steps_equal_separate_ones():
    q1, q2 = torch.randn(10, 6) * 3, -torch.rand(10, 6)
    t1 = torch.tensor(math.log(0.7), requires_grad=True)
    t2 = torch.tensor(math.log(2.0), requires_grad=True)
    w1, d1 = losses.e_step(q1, t1, 0.1)
    w2, d2 = losses.e_step(q2, t2, 1e-3)
    g1, g2 = torch.autograd.grad(d1 + d2, (t1, t2))
    w, d = losses.e_step(
        torch.stack([q1, q2], 1), torch.stack([t1, t2]).unsqueeze(-1), torch.tensor([[0.1], [1e-3]])
    )
    torch.testing.assert_close(w[:, 0], w1)
    torch.testing.assert_close(w[:, 1], w2)
    torch.testing.assert_close(d, d1 + d2)
    s1, s2 = torch.autograd.grad(d, (t1, t2))
    torch.testing.assert_close((s1, s2), (g1, g2))


def test_one_fit_to_summed_weights_equals_two_fits():
    a = torch.randn(12, 5, 2)
    w1, w2 = torch.softmax(torch.randn(12, 5), 0), torch.softmax(torch.randn(12, 5), 0)
    mean = torch.randn(5, 2, requires_grad=True)
    std = (torch.rand(5, 2) + 0.3).requires_grad_()
    two = sum(losses.weighted_log_likelihood(a, w, mean, std) for w in (w1, w2))
    one = losses.weighted_log_likelihood(a, w1 + w2, mean, std)
    torch.testing.assert_close(one, two)
    torch.testing.assert_close(
        torch.autograd.grad(one, (mean, std)), torch.autograd.grad(two, (mean, std))
    )


def test_in_place_critic_layers_compute_the_plain_forward_and_gradients():
    critic = Critic(4, 2, (16, 8), n_costs=2, lambda_init=3.0)
    x, a = torch.randn(6, 4), torch.randn(6, 2)
    c = critic
    h = torch.tanh(c.q_norm(c.state_in(x) + c.action_in(a.clamp(-1.0, 1.0))))
    lin = c.q_torso[0]
    expected = c.q_heads(torch.nn.functional.elu(lin(h)))
    got = critic.q(x, a)
    # The critic's tanh is 2·sigmoid(2x) − 1 (faster on CPU): equal to float precision.
    torch.testing.assert_close(got, expected, rtol=0, atol=2e-6)
    params = [p for n, p in critic.named_parameters() if not n.startswith("lam_")]
    g_got = torch.autograd.grad(got.sum(), params, allow_unused=True)
    g_exp = torch.autograd.grad(expected.sum(), params, allow_unused=True)
    for gg, ge in zip(g_got, g_exp, strict=True):
        if ge is not None:  # ELU's in-place backward reads its output: last-bit differences
            torch.testing.assert_close(gg, ge, rtol=1e-6, atol=1e-6)


def test_critic_with_a_one_dimensional_action_computes_the_plain_layer():
    # A 1-D action takes the broadcast-product path instead of the action Linear layer.
    critic = Critic(4, 1, (16, 8), n_costs=1, lambda_init=3.0)
    x, a = torch.randn(3, 6, 4), torch.randn(3, 6, 1) * 2
    c = critic
    h = torch.tanh(c.q_norm(c.state_in(x) + c.action_in(a.clamp(-1.0, 1.0))))
    expected = c.q_heads(torch.nn.functional.elu(c.q_torso[0](h)))
    got = critic.q(x, a)
    torch.testing.assert_close(got, expected, rtol=0, atol=2e-6)
    w = c.action_in.weight
    (g_got,) = torch.autograd.grad(got.sum(), w)
    (g_exp,) = torch.autograd.grad(expected.sum(), w)
    torch.testing.assert_close(g_got, g_exp, rtol=1e-5, atol=1e-6)


def test_network_tanh_is_torch_tanh_to_float_precision():
    x = torch.cat([torch.linspace(-12, 12, 100_001), torch.tensor([-1e4, -88.0, 0.0, 88.0, 1e4])])
    torch.testing.assert_close(networks.tanh(x), torch.tanh(x), rtol=0, atol=3e-7)
    assert networks.tanh(torch.tensor([-float("inf"), float("inf")])).tolist() == [-1.0, 1.0]
    y = torch.linspace(-5, 5, 1001, requires_grad=True)
    (g,) = torch.autograd.grad(networks.tanh(y).sum(), y)
    torch.testing.assert_close(g, 1 - torch.tanh(y.detach()) ** 2, rtol=0, atol=1e-6)


def test_critic_values_an_out_of_bounds_action_as_its_clipped_one():
    # The env executes clip(a): Q(s, a) must equal Q(s, clip(a)), and inside the bounds the
    # action must still matter (the clip is not a constant).
    critic = Critic(4, 1, (16, 8), n_costs=1, lambda_init=3.0)
    x = torch.randn(5, 4)
    far = torch.tensor([[-7.0], [-1.5], [1.2], [3.0], [40.0]])
    torch.testing.assert_close(critic.q(x, far), critic.q(x, far.clamp(-1.0, 1.0)))
    inside = critic.q(x, torch.full((5, 1), 0.5)) - critic.q(x, torch.full((5, 1), -0.5))
    assert inside.abs().max() > 1e-4


def test_critic_loss_weights_each_head():
    # cost_loss_weight scales only the cost heads' squared errors
    q, targets = torch.zeros(3, 4, 2), torch.stack([torch.ones(3, 4), 10 * torch.ones(3, 4)], -1)
    assert losses.critic_loss(q, targets).item() == pytest.approx(1 + 100)
    weighted = losses.critic_loss(q, targets, torch.tensor([1.0, 1e-2]))
    assert weighted.item() == pytest.approx(1 + 1)


def test_the_state_bound_is_the_best_sampled_return_less_the_slack_where_that_is_below_v_bar():
    # Two states: a swing-up state whose best sampled action reaches 40 (V̄_r = 90 unreachable),
    # and a balance state whose best reaches 98 (V̄_r + δ cleared: the fixed bound stays).
    q_r = torch.tensor([[30.0, 97.0], [40.0, 98.0], [35.0, 96.0]])  # [N samples, states]
    v_bar = torch.full((2,), 90.0)
    torch.testing.assert_close(losses.state_bound(v_bar, q_r, 2.0), torch.tensor([38.0, 90.0]))
    assert losses.state_bound(v_bar, q_r, None) is v_bar  # no slack: the fixed V̄_r


def test_lambda_falls_in_a_state_whose_policy_is_within_the_slack_of_its_best_action():
    # The swing-up state above: E_π Q_r = 35 breaks the fixed V̄_r = 90 by 55, so λ' would rise
    # to λ'_max and the cost be ignored; against V̄(s) = 40 − 6 = 34 the bound holds and λ' falls.
    lam_min, lam_max = losses.lambda_bounds(1e-3, -3.0)
    raw = torch.full((1,), 2.0, requires_grad=True)
    q_best = torch.tensor([[30.0], [40.0], [35.0]])
    bound = losses.state_bound(torch.full((1,), 90.0), q_best, 6.0)
    loss, _ = losses.lambda_loss(raw, torch.tensor([35.0]), bound, lam_min, lam_max)
    loss.backward()
    assert raw.grad.item() > 0  # descent lowers λ'
    raw.grad = None
    loss, _ = losses.lambda_loss(raw, torch.tensor([35.0]), 90.0, lam_min, lam_max)
    loss.backward()
    assert raw.grad.item() < 0  # against the fixed bound it rises
