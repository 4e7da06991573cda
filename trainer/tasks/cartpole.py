"""cartpole-swingup: the suite's swing-up without its control term; cost = |slider force| (N).

The suite's smooth reward is upright · centered · small_control · small_velocity
(dm_control/suite/cartpole.py, `Balance._get_reward`). The task reward keeps every factor but
small_control, so it still lies in [0, 1] and equals suite reward / suite_control_factor.
Observation (5): position = [cart x, cos θ, sin θ], then velocity = [cart ẋ, θ̇], with θ the
hinge angle (0 upright).
"""

from __future__ import annotations

import numpy as np
from dm_control.rl import control
from dm_control.suite import cartpole
from dm_control.utils import rewards

from trainer.task_specs import TaskSpec
from trainer.tasks.base import ControlFactorTask, actuator_force_norm


class SwingUp(ControlFactorTask, cartpole.Balance):
    """Swing the pole up from hanging and balance it, cart near the centre."""

    def __init__(self, reward_mode: str = "task", random=None) -> None:
        super().__init__(swing_up=True, sparse=False, random=random, reward_mode=reward_mode)

    def get_task_reward(self, physics) -> float:
        # The same factors as the suite's smooth reward, small_control left out.
        upright = (physics.pole_angle_cosine() + 1) / 2
        centered = (1 + rewards.tolerance(physics.cart_position(), margin=2)) / 2
        small_velocity = (1 + rewards.tolerance(physics.angular_vel(), margin=5).min()) / 2
        return float(upright.mean() * small_velocity * centered)

    def get_cost(self, physics) -> np.ndarray:
        return np.array([actuator_force_norm(physics)])


def build(spec: TaskSpec, reward_mode: str, random: np.random.RandomState) -> control.Environment:
    physics = cartpole.Physics.from_xml_string(*cartpole.get_model_and_assets())
    return control.Environment(
        physics,
        SwingUp(reward_mode=reward_mode, random=random),
        time_limit=spec.episode_seconds,
        control_timestep=spec.control_timestep,
    )
