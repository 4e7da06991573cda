"""The learner's fused update (trainer/fused_update.py) against its plain form (trainer/learner.py).

The fused form computes the target critic's state part once for all sampled actions, runs both
E-steps in one call, fits the policy once to the summed E-step weights, writes Gaussian
log-probs and KLs out, and takes one backward pass for the critic, policy and dual losses. The
plain form does each piece the plain way (torch.distributions, a critic call per sampled action
set, two E-steps, four fits, and one backward pass and optimiser step per loss in the paper's
order), so the two must give the same losses and move every parameter identically — also when
the fused losses go through torch.compile (``compile="on"``), which fuses them into one graph.
"""

from __future__ import annotations

import math
import os
import shutil

import numpy as np
import pytest
import torch

from trainer.actor import Actor
from trainer.config import TrainConfig
from trainer.duals import LOG_TEMPERATURE_MAX, LOG_TEMPERATURE_MIN, MPODuals
from trainer.fused_update import CompiledLosses
from trainer.immediate_cost import immediate_cost_for as exact_cost
from trainer.learner import Learner, plain_losses
from trainer.methods import get_method
from trainer.replay import SequenceReplay

CFG = dict(
    task="cartpole-swingup", policy_hidden=(32, 32), critic_hidden=(32, 32), batch_size=8,
    seq_len=3, num_samples=6, device="cpu", retrace=True, cost_loss_weight=1.0,
)  # fmt: skip
VARIANTS = {
    "constrained": {},
    # the cartpole preset's uncorrected returns and cost weight, scaled cost heads, λ' anti-windup
    "preset-scaled-antiwindup": dict(
        retrace=None, cost_loss_weight=None, cost_scale=10.0, lambda_antiwindup=True
    ),
    # conditional on z (goal inputs, per-state bound), partial traces
    "conditional": dict(task="cheetah-velocity", target_range=(0.0, 1.0), retrace_lambda=0.9),
    # no λ': the penalty objective on min(r, r̄)
    "clipped-penalty": dict(method="clipped-penalty", alpha=0.1),
    "constrained-global": dict(method="constrained-global"),
    # cost heads c(a) + cost_scale·f on the preset's n-step targets, and with Retrace
    "exact-cost": dict(
        retrace=None, cost_loss_weight=None, cost_scale=10.0, exact_immediate_cost=True
    ),
    "exact-cost-retrace": dict(exact_immediate_cost=True),
    # the state-dependent bound V̄(s) = min(V̄_r, max_a Q_r − δ), a slack inside Q_r's spread
    "state-bound": dict(bound_slack=0.05),
    # λ' in its own optimiser at its own rate
    "lambda-lr": dict(lambda_lr=1e-4),
}


def _sgd(L: Learner) -> None:
    # Plain SGD on both sides: the test is about the gradients, and Adam would turn last-bit
    # differences of near-zero gradients into full-size steps.
    L.critic_opt = torch.optim.SGD(L.critic_opt.params, lr=1e-2)
    if L.lambda_opt is not None:  # λ' at its own rate (lambda_lr), as the FusedAdam pair has it
        L.lambda_opt = torch.optim.SGD(L.lambda_opt.params, lr=1e-3)
    L.policy_opt = torch.optim.SGD(L.policy.parameters(), lr=1e-2)
    L.dual_opt = torch.optim.SGD(L.duals.parameters(), lr=1e-2)


def _state(L: Learner) -> dict[str, torch.Tensor]:
    out = {f"policy.{k}": v for k, v in L.policy.state_dict().items()}
    out.update({f"critic.{k}": v for k, v in L.critic.state_dict().items()})
    out.update({f"duals.{k}": v for k, v in L.duals.state_dict().items()})
    return out


def _learners(variant: str, **kinds: dict) -> tuple[SequenceReplay, dict[str, Learner]]:
    """A replay of real transitions and one learner per entry of ``kinds`` (Learner keyword
    arguments), all with the same initial weights."""
    kw = {k: v for k, v in {**CFG, **VARIANTS[variant]}.items() if v is not None}
    cfg = TrainConfig(**kw)
    actor = Actor(cfg, seed=0)
    env = actor.env
    replay = SequenceReplay(10_000, env.obs_size, env.goal_size, env.action_size, env.n_costs)
    replay.add(actor.collect(400)[0])
    args = (cfg, get_method(cfg), env.obs_size, env.goal_size, env.action_size, env.n_costs)
    out = {}
    for name, extra in kinds.items():
        torch.manual_seed(0)
        L = Learner(
            *args, replay, torch.device("cpu"), **extra, immediate_cost=exact_cost(cfg, env)
        )
        # Non-trivial std and λ' heads, so that σ's fit and Eq. 8's gradient are exercised:
        # λ'(s) spread around λ'_max instead of at it everywhere (where every state's gradient
        # would be projected away), a global λ' just inside it.
        with torch.no_grad():
            for w in (L.policy.std.weight, L.critic.lam_head.weight):
                w.copy_(torch.linspace(-0.5, 0.5, w.numel()).view_as(w))
            if L.critic.global_lambda is not None:
                L.critic.global_lambda.sub_(1.0)
        _sgd(L)
        out[name] = L
    return replay, out


def _assert_close(got, want, what: str) -> None:
    # atol 1e-5: float32 sums differ in the last bits with the thread count and the order of
    # the sums; every value here moves by ≥ 1e-3 per update, so a real difference still shows
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-5, msg=what)


def _assert_same_losses(got, want) -> None:
    for i, name in enumerate(("critic", "policy", "temperature")):
        _assert_close(got[i], want[i], f"{name} loss")
    assert got[3].keys() == want[3].keys()
    for key, value in got[3].items():
        if value is None:
            assert want[3][key] is None, key
        else:
            _assert_close(value, want[3][key], key)


needs_cxx = pytest.mark.skipif(
    shutil.which(os.environ.get("CXX", "g++")) is None, reason="torch.compile needs a C++ compiler"
)
# The compiled cases are `slow`: Inductor builds C++ for them (10-65 s each without its cache in
# /tmp/torchinductor_$USER), so `make test-fast` leaves them to `make test`.
CASES = [pytest.param(v, False, id=f"{v}-eager") for v in VARIANTS] + [
    pytest.param(v, True, id=f"{v}-compiled", marks=[needs_cxx, pytest.mark.slow])
    for v in ("constrained", "exact-cost")
]


@pytest.mark.parametrize("variant, compiled", CASES)
def test_fused_update_equals_the_plain_one(variant: str, compiled: bool):
    steps = 3
    if compiled:
        # Dynamo caches traces per function: an earlier case's learner compiled fused_losses
        # too, and tracing it again for this one would count as a recompile below.
        torch._dynamo.reset()
    replay, ls = _learners(
        variant, fast=dict(compile_update=compiled), plain=dict(plain=True), eager={}
    )
    fast, plain = ls["fast"], ls["plain"]
    assert plain._losses is plain_losses
    before = {k: v.clone() for k, v in _state(fast).items()}
    rng = np.random.default_rng(1)
    for k in range(steps):
        replay.rng = np.random.default_rng(rng.integers(1 << 30))
        batch = {k2: torch.from_numpy(v.copy()) for k2, v in replay.sample(8, 3).items()}
        for L in ls.values():
            L._batch = lambda b=batch: b  # the same sequences for all
        # the same losses on the same weights, batch and samples
        torch.manual_seed(100 + k)
        with torch._dynamo.config.patch(error_on_recompile=True):  # one trace for every update
            fused = fast._losses(fast, batch)
        torch.manual_seed(100 + k)
        _assert_same_losses(fused, plain_losses(fast, batch))
        # and the same step
        metrics = {}
        for name, L in ls.items():
            torch.manual_seed(100 + k)
            with torch._dynamo.config.patch(error_on_recompile=True):
                metrics[name] = L.step(with_metrics=k == steps - 1)
    assert metrics["fast"]["learner/updates"] == steps
    if compiled:
        assert fast.compiled is not None and fast.compiled.active  # not the eager fallback
        assert fast.compiled.failure is None
    # every logged metric (duals, λ statistics, KLs…) as the eager fused and the plain learner's
    for other in ("eager", "plain"):
        assert metrics["fast"].keys() == metrics[other].keys()
        for key, value in metrics["fast"].items():
            assert value == pytest.approx(metrics[other][key], rel=1e-4, abs=1e-5), (other, key)
    moved = 0
    for name, value in _state(fast).items():
        _assert_close(value, _state(plain)[name], name)
        moved += int(not torch.equal(value, before[name]))
    assert moved > 20  # the comparison is not between untouched networks


def test_duals_checkpoint_keeps_its_format_and_bounds():
    # Old checkpoints hold "duals" as these four log values; they load, and the temperatures
    # stay inside [1e-3, 1e3] however far a step pushes them.
    cfg = TrainConfig(**CFG)
    duals = MPODuals(cfg)
    old = {
        "log_temperature": torch.tensor(0.3), "log_temperature_penalty": torch.tensor(-1.0),
        "log_alpha_mean": torch.tensor(0.5), "log_alpha_cov": torch.tensor(2.0),
    }  # fmt: skip
    assert duals.state_dict().keys() == old.keys()
    duals.load_state_dict(old)
    assert duals.alpha_cov.item() == pytest.approx(math.exp(2.0))
    with torch.no_grad():
        duals.log_temperature.fill_(50.0)
        duals.log_temperature_penalty.fill_(-50.0)
    duals.project_temperatures_()
    assert duals.log_temperature.item() == pytest.approx(LOG_TEMPERATURE_MAX)
    assert duals.log_temperature_penalty.item() == pytest.approx(LOG_TEMPERATURE_MIN)
    assert 0.99e-3 <= duals.log_temperature_penalty.exp().item() <= 1.01e-3
    assert 0.99e3 <= duals.log_temperature.exp().item() <= 1.01e3
    # the KL duals stay inside their range too: a KL far above its bound for many steps
    for _ in range(1000):
        duals.kl_step_(torch.tensor(1e3), torch.tensor(0.0))
    assert duals.alpha_mean.item() == pytest.approx(1e6, rel=1e-4)
    assert duals.alpha_cov.item() == pytest.approx(1e-2, rel=1e-4)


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
