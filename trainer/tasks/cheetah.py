"""cheetah-velocity: reward = torso forward velocity (m/s), cost = mechanical power Σ|τ·q̇| (W).

The CPU-sized stand-in for the paper's Minitaur experiments (Sec. IV-B): the reward is the
forward velocity of the robot's base in the world frame, i.e. the torso's ẋ = qvel['rootx'],
which is also observation entry 8. (The suite's `speed()` is the whole body's centre-of-mass
velocity instead; both have the same average over a stride.) The target z is a lower bound on
that velocity: fixed for a run, or, for a conditional run, drawn z ~ U[z_min, z_max] at every
reset from the task's random state and observed by the agent (Sec. III-D). The trainer turns
z into V̄_r(z) = z/(1−γ). Observation (17): position = qpos[1:] (rootz, rooty, bthigh, bshin,
bfoot, fthigh, fshin, ffoot), then velocity = qvel (rootx, rootz, rooty, the 6 joints).
"""

from __future__ import annotations

import math

import numpy as np
from dm_control.rl import control
from dm_control.suite import cheetah

from trainer.task_specs import TaskSpec
from trainer.tasks.base import ConstrainedTask, mechanical_power


class CheetahVelocity(ConstrainedTask, cheetah.Cheetah):
    """Run forward at no less than the target velocity, using as little power as possible."""

    def __init__(
        self,
        target: float,
        target_range: tuple[float, float] | None = None,
        reward_mode: str = "task",
        random=None,
    ) -> None:
        super().__init__(random=random, reward_mode=reward_mode)
        self._target = float(target)
        self._target_range = target_range
        self.goal_size = 0 if target_range is None else 1

    @property
    def target(self) -> float:
        return self._target

    @property
    def goal(self) -> np.ndarray:
        return np.full(self.goal_size, self._target)

    def set_goal(self, value: float) -> None:
        if self._target_range is None:
            super().set_goal(value)  # raises: a fixed-target task has no goal to set
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"goal must be a finite velocity, got {value!r}")
        # Values outside the training range are allowed: Table III evaluates them too.
        self._target = value

    def initialize_episode(self, physics) -> None:
        super().initialize_episode(physics)
        if self._target_range is not None:
            self._target = float(self.random.uniform(*self._target_range))

    def get_task_reward(self, physics) -> float:
        return float(physics.named.data.qvel["rootx"][0])

    def get_cost(self, physics) -> np.ndarray:
        return np.array([mechanical_power(physics)])


def build(
    spec: TaskSpec,
    reward_mode: str,
    random: np.random.RandomState,
    target: float | None = None,
    target_range: tuple[float, float] | None = None,
) -> control.Environment:
    physics = cheetah.Physics.from_xml_string(*cheetah.get_model_and_assets())
    if target is None:
        # Conditional runs start from the middle of the range until the first reset draws z.
        target = spec.default_bound if target_range is None else sum(target_range) / 2
    task = CheetahVelocity(target, target_range, reward_mode=reward_mode, random=random)
    return control.Environment(
        physics, task, time_limit=spec.episode_seconds, control_timestep=spec.control_timestep
    )
