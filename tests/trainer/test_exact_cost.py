"""``exact_immediate_cost``: each cost head is c(a) + its network part, c(a) computed from the
action as the env computes the cost; refused where the cost is not a function of the action."""

from __future__ import annotations

import io
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from pydantic import ValidationError
from support.patience import patient
from support.server import local_client

from backend.main import create_app
from backend.settings import Settings
from storage.migrate import upgrade
from storage.tracker import Tracker
from trainer.config import TrainConfig
from trainer.immediate_cost import ImmediateCost
from trainer.learner import Learner
from trainer.loop import Trainer
from trainer.methods import get_method
from trainer.networks import Critic
from trainer.replay import SequenceReplay
from trainer.task_specs import TASK_SPECS
from trainer.tasks import make_env
from trainer.viewer.policy import ViewerPolicy

ACTION_COST_TASKS = sorted(n for n, s in TASK_SPECS.items() if s.costs_from_action)
OTHER_TASKS = sorted(n for n, s in TASK_SPECS.items() if not s.costs_from_action)


def test_the_registry_has_both_kinds():
    assert "cartpole-swingup" in ACTION_COST_TASKS and "cheetah-velocity" in OTHER_TASKS


@pytest.mark.parametrize("task", ACTION_COST_TASKS)
@pytest.mark.parametrize("cost_scale", [1.0, 10.0])
def test_cost_heads_are_the_envs_cost_plus_the_network_part(task: str, cost_scale: float):
    env = make_env(task, seed=0)
    exact = ImmediateCost.from_env(env)
    size = env.obs_size + env.goal_size
    torch.manual_seed(0)
    net = Critic(size, env.action_size, (16, 16), env.n_costs, lambda_init=1.0)
    critic = Critic(size, env.action_size, (16, 16), env.n_costs, 1.0, False, cost_scale, exact)
    assert critic.state_dict().keys() == net.state_dict().keys()  # no parameter, no buffer saved
    critic.load_state_dict(net.state_dict())
    # Real steps with normalised actions up to twice the bounds: the env clips what it executes.
    rng = np.random.default_rng(1)
    step = env.reset()
    obs, actions, costs = [], [], []
    for k in range(40):
        a = rng.uniform(-2.0, 2.0, env.action_size).astype(np.float32)
        if k == 0:
            a[:] = 3.0  # every dimension out of bounds
        obs.append(step.obs)
        step = env.step(
            (env.action_high + env.action_low) / 2 + (env.action_high - env.action_low) / 2 * a
        )
        actions.append(a)
        costs.append(step.costs)
    assert (np.abs(np.stack(actions)) > 1).any(axis=1).mean() > 0.3
    x, a = torch.as_tensor(np.stack(obs)), torch.as_tensor(np.stack(actions))
    with torch.no_grad():
        q, f = critic.q(x, a), net.q(x, a)
    torch.testing.assert_close(q[:, :1], f[:, :1])  # the reward head is untouched
    # Q_c − cost_scale·f_ψ = c(a), and c(a) is the cost the env reported for that step.
    c = (q[:, 1:] - cost_scale * f[:, 1:]).numpy()
    np.testing.assert_allclose(c, np.stack(costs), rtol=1e-5, atol=1e-4)
    assert c[0, 0] == pytest.approx(np.linalg.norm(env.physics.model.actuator_gear[:, 0]), 1e-5)


def test_a_task_whose_cost_needs_the_state_refuses_the_option(tmp_path: Path):
    for task in OTHER_TASKS:
        with pytest.raises(ValidationError, match="exact_immediate_cost: the cost of") as e:
            TrainConfig(task=task, exact_immediate_cost=True)
        assert len(str(e.value.errors()[0]["msg"]).splitlines()) == 1
        with pytest.raises(ValueError, match="not a function of the action"):
            ImmediateCost.from_env(make_env(task))
    # The CLI: one line naming the flag, exit 2.
    proc = subprocess.run(
        [sys.executable, "-m", "trainer", "--task", "cheetah-velocity", "--exact-immediate-cost"],
        capture_output=True, text=True, timeout=patient(60),
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --exact-immediate-cost:"), proc.stderr
    # The jobs API: 422 with the field in loc.
    settings = Settings(data_dir=tmp_path / "data", frontend_dist=tmp_path / "dist", executor="off")
    upgrade(settings.database_url)
    with local_client(create_app(settings)) as api:
        body = {"config": {"task": "cheetah-velocity", "exact_immediate_cost": True}}
        r = api.post("/api/jobs", json=body)
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["loc"] == ["body", "config", "exact_immediate_cost"], r.text
        assert api.get("/api/jobs").json()["count"] == 0


def test_the_learner_takes_c_exactly_when_the_option_is_on():
    cfg = TrainConfig(exact_immediate_cost=True, critic_hidden=(8,), policy_hidden=(8,))
    replay = SequenceReplay(10, 5, 0, 1, 1, streams=1, seed=0)
    with pytest.raises(ValueError, match="exact_immediate_cost"):
        Learner(cfg, get_method(cfg), 5, 0, 1, 1, replay, torch.device("cpu"))


# 480-step evaluations: the diagnostics score only states ≥ 459 steps before the episode's end.
FAST = dict(
    task="cartpole-swingup", exact_immediate_cost=True, steps=300, learning_starts=150,
    eval_every=300, eval_episodes=1, eval_max_steps=480, log_every=100, checkpoint_every=10_000,
    policy_hidden=(32, 32), critic_hidden=(32, 32), batch_size=8, seq_len=3, num_samples=4,
    cost_scale=10.0,
)  # fmt: skip


@pytest.mark.slow  # trains
def test_cartpole_trains_with_it_and_its_checkpoint_loads(tmp_path: Path):
    cfg = TrainConfig(**FAST)
    tracker = Tracker.from_uri(f"sqlite:///{tmp_path / 'anycost.db'}", data_dir=tmp_path)
    run_id = tracker.start_run(config=cfg.model_dump(mode="json"), task=cfg.task, method=cfg.method)
    trainer = Trainer(cfg, tracker, out=io.StringIO())
    assert trainer.run() == "succeeded" and trainer.learner.updates > 0
    ckpt = tracker.download_artifact(
        tracker.list_artifacts(kind="checkpoint")[-1]["path"], tmp_path
    )
    tracker.close()
    with sqlite3.connect(tmp_path / "anycost.db") as db:
        rows = db.execute('SELECT key, "values" FROM metrics WHERE run_id = ?', (run_id,))
        points = {}
        for key, blob in rows:
            points.setdefault(key, []).extend(np.frombuffer(blob, "<f8"))
    for key in ("critic/loss", "critic/q_c_mean", "mpo/policy_loss", "eval/sampled/penalty_full",
                "diag/q_c_bias", "lagrange/margin_mean"):  # fmt: skip
        assert points.get(key), key
    bad = {k: v for k, v in points.items() if not np.isfinite(v).all()}
    assert not bad, bad
    # The checkpoint holds the same tensors as one without the option, and the viewer's critic,
    # rebuilt from it, gives the learner's Q_c, c(a) included.
    learner = trainer.learner
    plain_cfg = TrainConfig(**{**FAST, "exact_immediate_cost": False})
    plain = Learner(
        plain_cfg, get_method(plain_cfg), 5, 0, 1, 1, trainer.replay, torch.device("cpu")
    )
    state = learner.state_dict()
    for name in ("critic", "target_critic"):
        assert state[name].keys() == plain.state_dict()[name].keys()
    viewer = ViewerPolicy(ckpt)
    x = torch.randn(16, 5)
    a = torch.linspace(-1.5, 1.5, 16)[:, None]
    with torch.no_grad():
        torch.testing.assert_close(viewer.probe.critic.q(x, a), learner.critic.q(x, a))
        plain.load_state_dict(state)  # and it loads into a learner without the option
        f = plain.critic.q(x, a)
        q = learner.critic.q(x, a)
    torch.testing.assert_close(q[:, 1] - f[:, 1], 10.0 * a[:, 0].clamp(-1, 1).abs())  # gear 10
    assert viewer.cfg.exact_immediate_cost  # the stored config keeps the option
