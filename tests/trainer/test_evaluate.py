"""Tables II and III's cells as one evaluation episode scores them, on real cheetah physics: the
first 100 ms are left out of the overshoot, the actual velocity and the penalty (the paper:
"the first 100 ms are clipped to disregard transient behavior when starting from a
stand-still"), and the full-episode penalty stays Table I's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trainer.evaluate import run_episode
from trainer.tasks import make_env

STEPS = 60


class FixedActions:
    """An acting policy that plays a fixed sequence of full-scale actions (a real gait is not
    needed: the scoring is what is checked)."""

    def __init__(self, actions: np.ndarray):
        self.actions = actions
        self.t = 0

    def act(
        self, obs: np.ndarray, goal: np.ndarray, sample: bool = True
    ) -> tuple[np.ndarray, float]:
        a = self.actions[self.t]
        self.t += 1
        return a, 0.0

    def to_env(self, action: np.ndarray) -> np.ndarray:
        return action


def _replay(target: float, actions: np.ndarray) -> tuple[list[float], list[float]]:
    """The same episode stepped by hand: each step's velocity and summed cost."""
    env = make_env("cheetah-velocity", seed=3, target=target)
    env.reset()
    velocities, penalties = [], []
    for a in actions:
        step = env.step(a)
        velocities.append(step.info["velocity"])
        penalties.append(float(step.costs.sum()))
    return velocities, penalties


@pytest.mark.parametrize("target", [0.5, 2.0])
def test_velocity_cells_leave_out_the_first_100_ms(target: float) -> None:
    env = make_env("cheetah-velocity", seed=3, target=target)
    actions = np.random.default_rng(0).uniform(-1, 1, (STEPS, env.action_size))
    scored = run_episode(env, FixedActions(actions), sample=True, max_steps=STEPS)

    velocities, penalties = _replay(target, actions)
    skip = math.ceil(0.1 / env.spec.control_timestep - 1e-9)
    assert 0 < skip < STEPS // 2
    assert scored["velocity"] == pytest.approx(np.mean(velocities[skip:]))
    assert scored["overshoot"] == pytest.approx(np.mean(velocities[skip:]) - target)
    assert scored["penalty_settled"] == pytest.approx(np.mean(penalties[skip:]))
    assert scored["penalty_full"] == pytest.approx(np.mean(penalties))
    # the start from a stand-still differs from the rest, so leaving it out changes the cells
    assert scored["penalty_settled"] != pytest.approx(scored["penalty_full"])
    assert scored["velocity"] != pytest.approx(np.mean(velocities))


def test_a_task_without_a_velocity_has_no_velocity_cells() -> None:
    env = make_env("cartpole-swingup", seed=0)
    actions = np.zeros((20, env.action_size))
    scored = run_episode(env, FixedActions(actions), sample=True, max_steps=20)
    assert {"velocity", "overshoot", "penalty_settled"}.isdisjoint(scored)


class StandStill:
    """Zero torque every step: each target's overshoot is then minus the target plus the same
    drift, so the grid's average and an extra target's cell can be told apart."""

    def act(self, obs: np.ndarray, goal: np.ndarray, sample: bool = True):
        return np.zeros(6), 0.0

    def to_env(self, action: np.ndarray) -> np.ndarray:
        return action


def test_extra_targets_are_scored_on_their_own_and_left_out_of_the_average() -> None:
    from trainer.config import TrainConfig
    from trainer.evaluate import evaluate

    cfg = TrainConfig(task="cheetah-velocity", method="constrained", target_range=(0.0, 1.0),
                      eval_grid=3, eval_extra_targets=(2.5,), eval_episodes=1,
                      eval_max_steps=30)  # fmt: skip
    env = make_env("cheetah-velocity", seed=0, target_range=cfg.target_range)
    m = evaluate(env, StandStill(), cfg)
    grid = [m[f"eval/sampled/z={z:g}/overshoot"] for z in (0.0, 0.5, 1.0)]
    assert m["eval/sampled/z=2.5/overshoot"] == pytest.approx(
        m["eval/sampled/z=2.5/velocity"] - 2.5
    )
    assert m["eval/sampled/overshoot"] == pytest.approx(np.mean(grid))  # the grid's only


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"target": 1.0, "eval_extra_targets": (2.0,)}, "only a conditional run"),
        ({"target_range": (0.0, 1.0), "eval_extra_targets": (99.0,)}, "outside the reward range"),
    ],
)
def test_extra_targets_need_a_conditional_run_and_a_reachable_value(fields, message) -> None:
    from pydantic import ValidationError

    from trainer.config import TrainConfig

    with pytest.raises(ValidationError, match=message):
        TrainConfig(task="cheetah-velocity", method="constrained", **fields)
