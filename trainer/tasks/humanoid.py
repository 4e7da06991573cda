"""humanoid-stand and humanoid-walk without the control term; cost = ‖gear·u‖₂ (N·m).

The suite's reward is small_control · standing · upright · (dont_move for stand, move for walk)
(dm_control/suite/humanoid.py, `Humanoid.get_reward`). The task reward keeps every factor but
small_control. Observation (67), in the suite's key order: joint_angles (21), head_height (1),
extremities (12), torso_vertical (3), com_velocity (3), velocity (27).
"""

from __future__ import annotations

import numpy as np
from dm_control.rl import control
from dm_control.suite import humanoid
from dm_control.utils import rewards

from trainer.task_specs import TaskSpec
from trainer.tasks.base import ControlFactorTask, actuator_force_norm

_MOVE_SPEED = {"stand": 0.0, "walk": humanoid._WALK_SPEED}


class Humanoid(ControlFactorTask, humanoid.Humanoid):
    """Stand up (move_speed 0) or walk at ≥ move_speed m/s, with the 21 hinge motors."""

    def __init__(self, move_speed: float, reward_mode: str = "task", random=None) -> None:
        super().__init__(
            move_speed=move_speed, pure_state=False, random=random, reward_mode=reward_mode
        )

    def get_task_reward(self, physics) -> float:
        # The same factors as the suite's reward, small_control left out.
        standing = rewards.tolerance(
            physics.head_height(),
            bounds=(humanoid._STAND_HEIGHT, float("inf")),
            margin=humanoid._STAND_HEIGHT / 4,
        )
        upright = rewards.tolerance(
            physics.torso_upright(),
            bounds=(0.9, float("inf")),
            sigmoid="linear",
            margin=1.9,
            value_at_margin=0,
        )
        horizontal_velocity = physics.center_of_mass_velocity()[[0, 1]]
        if self._move_speed == 0:
            motion = rewards.tolerance(horizontal_velocity, margin=2).mean()
        else:
            move = rewards.tolerance(
                np.linalg.norm(horizontal_velocity),
                bounds=(self._move_speed, float("inf")),
                margin=self._move_speed,
                value_at_margin=0,
                sigmoid="linear",
            )
            motion = (5 * move + 1) / 6
        return float(standing * upright * motion)

    def get_cost(self, physics) -> np.ndarray:
        return np.array([actuator_force_norm(physics)])


def build(spec: TaskSpec, reward_mode: str, random: np.random.RandomState) -> control.Environment:
    physics = humanoid.Physics.from_xml_string(*humanoid.get_model_and_assets())
    task = Humanoid(move_speed=_MOVE_SPEED[spec.task], reward_mode=reward_mode, random=random)
    return control.Environment(
        physics, task, time_limit=spec.episode_seconds, control_timestep=spec.control_timestep
    )
