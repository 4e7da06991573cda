"""Scheduled learner settings (issue 14): the covariance bound ε_Σ and the policy's learning rate
change at the configured env step, in a real run as in the config, and the run's metrics show
the value in force."""

from __future__ import annotations

import pytest
import torch
from pydantic import ValidationError
from test_smoke import _train

from storage import Store
from trainer.config import TrainConfig
from trainer.learner import Learner
from trainer.methods import get_method
from trainer.replay import SequenceReplay


def test_the_bound_in_force_changes_at_the_configured_step():
    cfg = TrainConfig(epsilon_cov=1e-5, epsilon_cov_final=1e-3, epsilon_cov_after=20_000)
    assert cfg.epsilon_cov_at(0) == cfg.epsilon_cov_at(19_999) == 1e-5
    assert cfg.epsilon_cov_at(20_000) == cfg.epsilon_cov_at(10**6) == 1e-3
    # no schedule (the humanoid preset has none): one bound throughout
    assert TrainConfig(task="humanoid-stand").epsilon_cov_at(10**6) == 1e-5


def test_the_cartpole_preset_loosens_the_bound_after_the_swing_up_phase():
    cfg = TrainConfig(task="cartpole-swingup")
    assert cfg.epsilon_cov_at(24_999) == 1e-5 and cfg.epsilon_cov_at(25_000) == 1e-3
    # the way to one bound throughout: the same value for both
    one = TrainConfig(task="cartpole-swingup", epsilon_cov=1e-4, epsilon_cov_final=1e-4)
    assert one.epsilon_cov_at(0) == one.epsilon_cov_at(10**6) == 1e-4


def test_a_switch_step_without_the_bound_to_switch_to_is_refused():
    with pytest.raises(ValidationError, match="epsilon_cov_after: needs epsilon_cov_final"):
        TrainConfig(task="humanoid-stand", epsilon_cov_after=20_000)


def test_the_policy_learning_rate_changes_at_the_configured_step():
    cfg = TrainConfig(policy_lr=3e-4, policy_lr_final=3e-5, policy_lr_after=50_000)
    assert cfg.policy_lr_at(0) == cfg.policy_lr_at(49_999) == 3e-4
    assert cfg.policy_lr_at(50_000) == cfg.policy_lr_at(10**6) == 3e-5
    assert TrainConfig(task="humanoid-stand").policy_lr_at(10**6) == 3e-4  # no schedule
    # the cartpole preset adapts its rate to the mean KL instead of a step (policy_lr_kl_adapt)
    cartpole = TrainConfig(task="cartpole-swingup")
    assert cartpole.policy_lr_kl_adapt and cartpole.policy_lr_at(10**6) == 3e-4
    with pytest.raises(ValidationError, match="policy_lr_after: needs policy_lr_final"):
        TrainConfig(task="humanoid-stand", policy_lr_after=20_000)


def test_the_policy_learning_rate_can_follow_the_policy_std():
    """policy_lr_std_ref: the rate scales with σ̄ / ref below ref (the mean's KL per period
    stays put as σ falls), never above the rate it scales; unmeasured σ leaves it as it is."""
    cfg = TrainConfig(policy_lr=3e-4, policy_lr_std_ref=0.5)
    assert cfg.policy_lr_at(0, std=None) == 3e-4
    assert cfg.policy_lr_at(0, std=0.8) == 3e-4
    assert cfg.policy_lr_at(0, std=0.05) == pytest.approx(3e-5)
    both = TrainConfig(
        policy_lr=3e-4, policy_lr_final=1e-4, policy_lr_after=10, policy_lr_std_ref=0.5
    )
    assert both.policy_lr_at(20, std=0.25) == pytest.approx(5e-5)  # the schedule, then σ's share
    assert TrainConfig(policy_lr=3e-4).policy_lr_at(0, std=0.01) == 3e-4  # off by default


def _small_learner(**options) -> Learner:
    cfg = TrainConfig(task="cartpole-swingup", critic_hidden=(8, 8), policy_hidden=(8, 8),
                      policy_lr=3e-4, epsilon_mean=0.05, **options)  # fmt: skip
    replay = SequenceReplay(100, 5, 0, 1, 1, streams=1, seed=0)
    return Learner(cfg, get_method(cfg), 5, 0, 1, 1, replay, torch.device("cpu"))


def test_the_policy_rate_follows_the_mean_kl_of_each_period():
    """policy_lr_kl_adapt: a period over ε_μ = 0.05 cuts the step by 1.5, one under ε_μ / 2
    gives it back (never past the schedule's rate), one between leaves it; a checkpoint keeps
    the factor, so a resumed run steps as it did."""
    L = _small_learner(policy_lr_kl_adapt=True)
    period = L.cfg.target_update_period

    def end_period(kl: float) -> float:
        L._kl_period_sum.fill_(kl * period)
        L._adapt_policy_lr()
        return L.policy_opt.lr

    assert end_period(0.08) == pytest.approx(3e-4 / 1.5)
    assert end_period(0.08) == pytest.approx(3e-4 / 1.5**2)
    assert end_period(0.04) == pytest.approx(3e-4 / 1.5**2)  # inside the bound: kept
    assert end_period(0.01) == pytest.approx(3e-4 / 1.5)
    assert end_period(0.01) == end_period(0.01) == pytest.approx(3e-4)  # capped at the schedule
    end_period(0.09)
    L.set_policy_lr(3e-5)  # the schedule's own step still applies, under the factor
    assert L.policy_opt.lr == L.policy_lr == pytest.approx(3e-5 / 1.5)
    resumed = _small_learner(policy_lr_kl_adapt=True)
    resumed.load_state_dict(L.state_dict())
    resumed.set_policy_lr(3e-5)
    assert resumed.policy_opt.lr == pytest.approx(3e-5 / 1.5)
    assert _small_learner().policy_lr_scale == 1.0  # off by default


@pytest.mark.slow  # trains
def test_a_run_whose_mean_kl_breaks_its_bound_takes_smaller_steps(tmp_path):
    run_id, status, trainer, _ = _train(
        tmp_path, policy_lr=3e-4, policy_lr_kl_adapt=True, epsilon_mean=1e-12,
        target_update_period=20, log_every=50,
    )  # fmt: skip
    assert status == "succeeded"
    learner = trainer.learner
    periods = learner.updates // 20
    assert periods >= 3 and learner.policy_lr_scale == pytest.approx(1.5**-periods, rel=1e-6)
    store = Store(f"sqlite:///{tmp_path / 'anycost.db'}", tmp_path)
    try:
        rates = store.read_full(run_id, ["mpo/policy_lr"])["mpo/policy_lr"].values
    finally:
        store.close()
    assert rates[-1] < rates[0] <= 3e-4 and (rates[1:] <= rates[:-1]).all()


@pytest.mark.slow  # trains
def test_a_run_scales_its_policy_rate_by_the_std_it_measured(tmp_path):
    run_id, status, trainer, _ = _train(
        tmp_path, policy_lr=3e-4, policy_lr_std_ref=5.0, log_every=50,
    )  # fmt: skip
    assert status == "succeeded"
    learner = trainer.learner
    assert learner.std_seen < 5.0
    assert learner.policy_opt.lr == pytest.approx(3e-4 * learner.std_seen / 5.0, rel=1e-6)
    store = Store(f"sqlite:///{tmp_path / 'anycost.db'}", tmp_path)
    try:
        logged = store.read_full(run_id, ["mpo/policy_lr", "mpo/std_mean"])
    finally:
        store.close()
    rates, stds = logged["mpo/policy_lr"].values, logged["mpo/std_mean"].values
    # every logged rate is the base rate times a σ the learner measured (≤ 1 interval behind)
    assert (rates < 3e-4).all() and rates == pytest.approx(3e-4 * stds / 5.0, rel=0.2)


@pytest.mark.slow  # trains
def test_a_run_logs_the_values_it_used_before_and_after_the_switch(tmp_path):
    run_id, status, trainer, _ = _train(
        tmp_path, epsilon_cov=1e-5, epsilon_cov_final=1e-3, epsilon_cov_after=250,
        policy_lr=3e-4, policy_lr_final=3e-5, policy_lr_after=250, log_every=50,
    )  # fmt: skip
    assert status == "succeeded"
    assert trainer.learner.duals.epsilon_cov == 1e-3
    assert trainer.learner.policy_opt.lr == trainer.learner.policy_lr == 3e-5
    store = Store(f"sqlite:///{tmp_path / 'anycost.db'}", tmp_path)
    try:
        logged = store.read_full(run_id, ["mpo/epsilon_cov", "mpo/policy_lr"])
    finally:
        store.close()
    for key, before, after in (("mpo/epsilon_cov", 1e-5, 1e-3), ("mpo/policy_lr", 3e-4, 3e-5)):
        series = logged.get(key)
        assert series is not None, f"{key} was not logged"
        # each point is the mean over its log interval: the one holding step 250 mixes the two
        by_step = dict(zip(series.steps.tolist(), series.values.tolist(), strict=True))
        assert by_step[200] == pytest.approx(before) and by_step[300] == pytest.approx(after)
