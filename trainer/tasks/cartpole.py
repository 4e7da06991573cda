"""cartpole-swingup: the suite's swing-up without its control term; cost = |slider force| (N).

The suite's smooth reward is upright · centered · small_control · small_velocity
(dm_control/suite/cartpole.py, `Balance._get_reward`). The task reward keeps every factor but
small_control, so it still lies in [0, 1] and equals suite reward / suite_control_factor.
Observation (5): position = [cart x, cos θ, sin θ], then velocity = [cart ẋ, θ̇], with θ the
hinge angle (0 upright).
"""

from __future__ import annotations

import collections

import numpy as np
from dm_control.rl import control
from dm_control.suite import cartpole

from trainer.task_specs import TaskSpec
from trainer.tasks.base import ControlFactorTask, actuator_force_norm, gaussian_tolerance

# Flat indices into a body's row of data.xmat (row-major 3×3): the suite's 'zz' and 'xz'.
_ZZ, _XZ = 8, 2


class SwingUp(ControlFactorTask, cartpole.Balance):
    """Swing the pole up from hanging and balance it, cart near the centre."""

    def __init__(self, reward_mode: str = "task", random=None) -> None:
        super().__init__(swing_up=True, sparse=False, random=random, reward_mode=reward_mode)

    # Reward and observation read physics.data by index instead of through the suite's named
    # views (the same numbers: cart_position is qpos of the slider, pole_angle_cosine the 'zz'
    # entry of the poles' xmat, bodies 2…), and evaluate the tolerances on scalars: string
    # indexing and numpy calls on 1-element arrays cost more than the physics step itself.
    def _slider(self, physics) -> int:
        model = physics.model
        if getattr(self, "_slider_model", None) is not model:
            self._slider_model = model
            self._slider_adr = int(model.jnt_qposadr[model.name2id("slider", "joint")])
        return self._slider_adr

    def get_task_reward(self, physics) -> float:
        # The same factors as the suite's smooth reward, small_control left out.
        data = physics.data
        cosines = data.xmat[2:, _ZZ]
        upright = (float(cosines[0]) + 1) / 2 if len(cosines) == 1 else ((cosines + 1) / 2).mean()
        centered = (1 + gaussian_tolerance(float(data.qpos[self._slider(physics)]), 2.0)) / 2
        small_velocity = (1 + min(gaussian_tolerance(float(w), 5.0) for w in data.qvel[1:])) / 2
        return float(upright * small_velocity * centered)

    def get_observation(self, physics) -> collections.OrderedDict:
        """The suite's observation (position = [x, cos, sin] of bounded_position, velocity)."""
        data = physics.data
        obs = collections.OrderedDict()
        obs["position"] = np.concatenate(
            ([data.qpos[self._slider(physics)]], data.xmat[2:, (_ZZ, _XZ)].ravel())
        )
        obs["velocity"] = data.qvel.copy()
        return obs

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
