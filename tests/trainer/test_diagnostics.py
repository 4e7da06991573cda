"""The evaluation diagnostics (trainer/diagnostics.py) against returns worked out by hand, and
in a real run: every evaluation logs them."""

from __future__ import annotations

import io
import sqlite3
import time

import numpy as np
import pytest
import torch

from storage.tracker import Tracker
from trainer.config import TrainConfig
from trainer.diagnostics import DiagnosticsProbe, discounted_returns
from trainer.learner import Learner
from trainer.loop import Trainer
from trainer.methods import get_method
from trainer.replay import SequenceReplay
from trainer.tasks.env import Step

SMALL = dict(policy_hidden=(16, 16), critic_hidden=(16, 16), batch_size=4, seq_len=3,
             num_samples=4, compile="off")  # fmt: skip


def test_discounted_returns_match_the_sum_written_out():
    rng = np.random.default_rng(0)
    x, disc, gamma = rng.normal(size=(7, 2)), np.ones(7), 0.9
    disc[3] = 0.0  # a true terminal after step 3: nothing after it counts
    tail = np.array([5.0, -1.0])
    got = discounted_returns(x, disc, gamma, tail)
    for t in range(7):
        want, weight = np.zeros(2), 1.0
        for k in range(t, 7):
            want += weight * x[k]
            weight *= gamma * disc[k]
        want += weight * tail
        np.testing.assert_allclose(got[t], want, rtol=1e-12)


def _learner(q_r: float, q_c: float, lam: float, **kw) -> tuple[Learner, TrainConfig]:
    """A cartpole learner whose critic reads Q = (q_r, q_c) and λ' = lam everywhere."""
    cfg = TrainConfig(task="cartpole-swingup", method="constrained", bound=0.9, **SMALL, **kw)
    replay = SequenceReplay(100, 5, 0, 1, 1, streams=1, seed=0)
    learner = Learner(cfg, get_method(cfg), 5, 0, 1, 1, replay, torch.device("cpu"))
    with torch.no_grad():
        heads = learner.critic.q_heads
        heads.weight.zero_()
        heads.bias.copy_(torch.tensor([q_r, q_c]) / learner.critic.head_scale)
        learner.critic.lam_head.weight.zero_()
        learner.critic.lam_head.bias.fill_(lam)
    return learner, cfg


def _episode(probe: DiagnosticsProbe, rewards: np.ndarray, cos: np.ndarray, cost: float) -> None:
    """Feed the probe one episode with these per-step rewards and pole cosines."""
    obs = lambda c: np.array([0.0, c, 0.0, 0.0, 0.0], np.float32)  # noqa: E731
    empty = np.zeros(0, np.float32)
    probe.start(Step(obs(cos[0]), empty, 0.0, np.zeros(1, np.float32), True, False, 1.0))
    for t, r in enumerate(rewards):
        nxt = obs(cos[min(t + 1, len(cos) - 1)])
        info = {"task_reward": float(r), "original_reward": float(r)}
        last = t == len(rewards) - 1
        probe.record(np.zeros(1, np.float32),
                     Step(nxt, empty, float(r), np.array([cost], np.float32), False, last, 1.0, info))  # fmt: skip
    probe.finish()


def test_critic_bias_is_q_minus_the_rollouts_discounted_return():
    # A constant reward r held for ever is worth r/(1−γ) = 95 (γ = 0.99) in every state, a
    # constant cost c is worth 100·c: a critic reading 80 and 300 is 15 low and 100 high.
    learner, cfg = _learner(q_r=80.0, q_c=300.0, lam=100.0)
    probe = DiagnosticsProbe(learner, get_method(cfg), cfg)
    cos = np.where(np.arange(1000) < 300, -1.0, 1.0)  # hanging for 300 steps, then upright
    _episode(probe, np.full(1000, 0.95), cos, cost=2.0)
    m = probe.metrics()
    assert m["diag/q_r_bias"] == pytest.approx(-15.0, abs=1e-3)
    assert m["diag/q_c_bias"] == pytest.approx(100.0, abs=1e-2)
    assert m["diag/q_r_bias_balance"] == pytest.approx(-15.0, abs=1e-3)
    # Every state's own return (95) meets V̄_r = 0.9/0.01 = 90, and λ' sits at λ'_max in all.
    assert m["diag/meeting_frac"] == 1.0
    assert m["diag/lambda_at_max_meeting"] == 1.0 and m["diag/lambda_at_max_balance"] == 1.0
    assert 0.0 < m["diag/std_balance"] <= cfg.max_std
    assert probe.metrics() == {}  # scored episodes are consumed


def test_states_that_miss_the_bound_by_their_return_are_not_counted_as_meeting():
    learner, cfg = _learner(q_r=50.0, q_c=0.0, lam=-100.0)  # λ' at its lower clamp
    probe = DiagnosticsProbe(learner, get_method(cfg), cfg)
    rewards = np.where(np.arange(1000) < 500, 0.0, 1.0)  # nothing for 500 steps, then 1
    _episode(probe, rewards, np.ones(1000), cost=0.0)
    m = probe.metrics()
    # Scored states are t < 1000 − 459 (tail weight ≤ 1 %); G(t) = 0.99^(500−t)·100 ≥ 90 only
    # for t ≥ 490: 51 of the 541 scored states.
    assert m["diag/meeting_frac"] == pytest.approx(51 / 541)
    assert m["diag/lambda_at_max_meeting"] == 0.0


@pytest.mark.slow  # trains
def test_every_evaluation_of_a_run_logs_the_diagnostics_and_where_the_time_went(tmp_path):
    cfg = TrainConfig(task="cartpole-swingup", method="constrained", steps=400, learning_starts=200,
                      eval_every=200, eval_episodes=1, log_every=200, **SMALL)  # fmt: skip
    tracker = Tracker.from_uri(f"sqlite:///{tmp_path / 'anycost.db'}", data_dir=tmp_path)
    tracker.start_run(config=cfg.model_dump(mode="json"), task=cfg.task, method=cfg.method)
    start = time.perf_counter()
    assert Trainer(cfg, tracker, out=io.StringIO()).run() == "succeeded"
    wall = time.perf_counter() - start
    tracker.close()
    with sqlite3.connect(tmp_path / "anycost.db") as db:
        rows = db.execute(
            "SELECT key, count FROM latest_metrics WHERE key LIKE 'diag/%'"
        ).fetchall()
        clock = dict(
            db.execute("SELECT key, value FROM latest_metrics WHERE key LIKE 'time/%'").fetchall()
        )
    # Where the time went: every part measured, together no more than the run took.
    assert {"time/act_s", "time/learn_s", "time/eval_s", "time/checkpoint_s"} <= clock.keys()
    assert clock["time/learn_s"] > 0 and clock["time/eval_s"] > 0
    assert sum(clock.values()) <= wall
    counts = dict(rows)
    for key in ("diag/q_r_bias", "diag/q_c_bias", "diag/lambda_at_max", "diag/std_mean",
                "diag/penalty_gap_full", "diag/penalty_gap_last_half"):  # fmt: skip
        assert counts.get(key) == 2, (key, counts)  # evaluations at 200 and 400 steps
