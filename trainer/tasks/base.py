"""What every anycost task adds to a dm_control suite Task: a task reward, costs and a goal.

A task class is `class X(ConstrainedTask, suite.SomeTask)`: the suite class keeps its physics,
initial states and observations; `ConstrainedTask` adds, in the suite's style,

  get_task_reward(physics)      the reward the constrained agent is bounded on (Sec. IV)
  get_original_reward(physics)  the suite's own reward, unchanged (Table I "original")
  get_reward(physics)           one of the two, chosen by `reward_mode`; it computes both once
                                per step and leaves them in `last_rewards` for the env's info
  get_cost(physics)             np.ndarray of the costs c(s, a), one entry per cost term

and the functions below compute the physical quantities the costs are made of.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

REWARD_MODES = ("task", "original")


def check_reward_mode(reward_mode: str) -> None:
    if reward_mode not in REWARD_MODES:
        raise ValueError(f"reward_mode: expected one of {REWARD_MODES}, got {reward_mode!r}")


class ConstrainedTask:
    """Mixin placed before a suite Task in the bases; all randomness stays in `self.random`."""

    def __init__(self, *args, reward_mode: str = "task", **kwargs) -> None:
        check_reward_mode(reward_mode)
        self.reward_mode = reward_mode
        super().__init__(*args, **kwargs)

    # Goals: only conditional tasks (see cheetah.py) have one.
    goal_size = 0

    @property
    def goal(self) -> np.ndarray:
        return np.zeros(0)

    def set_goal(self, value: float) -> None:
        raise ValueError(f"{type(self).__name__} has no goal to set: it is not conditional")

    def get_task_reward(self, physics) -> float:
        raise NotImplementedError

    def get_cost(self, physics) -> np.ndarray:
        raise NotImplementedError

    def get_original_reward(self, physics) -> float:
        return float(super().get_reward(physics))

    def get_rewards(self, physics) -> tuple[float, float]:
        """(task reward, original reward) at the current state."""
        return self.get_task_reward(physics), self.get_original_reward(physics)

    last_rewards: tuple[float, float] = (0.0, 0.0)
    """(task reward, original reward) of the latest step, set by get_reward"""

    def get_reward(self, physics) -> float:
        self.last_rewards = self.get_rewards(physics)
        return self.last_rewards[1 if self.reward_mode == "original" else 0]


class ControlFactorTask(ConstrainedTask):
    """A suite task whose reward is (other factors) × suite_control_factor: cartpole, humanoid.

    get_task_reward returns the other factors; the original reward is then that product with
    the control factor put back, which equals the suite's get_reward (tests/trainer/test_tasks.py
    checks it against the suite over whole episodes) at half the cost of evaluating both.
    """

    def get_rewards(self, physics) -> tuple[float, float]:
        task_reward = self.get_task_reward(physics)
        return task_reward, task_reward * suite_control_factor(physics)


def suite_control_factor(physics) -> float:
    """The suite's "small control" factor of cartpole and humanoid rewards, in [0.8, 1].

    Both suites multiply their reward by (4 + mean_i tol(u_i)) / 5, where tol is 1 at u = 0 and
    falls quadratically to 0 at |u| = 1. Removing exactly this factor gives the task reward.
    That tolerance (rewards.tolerance with bounds (0, 0), margin 1, value_at_margin 0, sigmoid
    "quadratic") is 1 − u² for |u| < 1 and 0 beyond, written out here: it runs every step.
    """
    u = physics.data.ctrl
    if len(u) == 1:
        x = float(u[0])
        return (4.0 + (1.0 - x * x if abs(x) < 1 else 0.0)) / 5.0
    return float((4.0 + np.mean(np.where(np.abs(u) < 1, 1.0 - u * u, 0.0))) / 5.0)


_GAUSSIAN_SCALE = math.sqrt(-2 * math.log(0.1))


def gaussian_tolerance(x: float, margin: float) -> float:
    """rewards.tolerance(x, bounds=(0, 0), margin=margin) (gaussian, value 0.1 at the margin)
    for one float, with the suite's arithmetic but without numpy's per-call overhead."""
    if x == 0.0:
        return 1.0
    d = abs(x) / margin * _GAUSSIAN_SCALE
    return math.exp(-0.5 * (d * d))


def actuator_force_norm(physics) -> float:
    """L2 norm of the force each actuator applies to its joint: ‖gear ⊙ actuator_force‖₂.

    For the suite's motors actuator_force = u (gain 1), so this is ‖gear·u‖₂ in N for slide
    joints and N·m for hinges; for a 1-D actuator it is |gear·u|.
    """
    force = physics.data.actuator_force
    gear = physics.model.actuator_gear
    if len(force) == 1:
        return abs(float(gear[0, 0]) * float(force[0]))
    f = gear[:, 0] * force
    return math.sqrt(float(f @ f))


def control_norm_gear(physics) -> np.ndarray:
    """The gear g with actuator_force_norm(physics) = ‖g ⊙ u‖₂ for the executed action u alone.

    That holds where every actuator's force is its control: a motor of gain 1 without bias,
    activation dynamics or force limit (MuJoCo clips u to ctrlrange, as TaskEnv clips it to the
    action bounds). A model with any other actuator is a ValueError: its control norm would
    depend on the state.
    """
    m = physics.model
    plain = (
        (m.actuator_gaintype == int(mujoco.mjtGain.mjGAIN_FIXED)).all()
        and (m.actuator_gainprm[:, 0] == 1.0).all()
        and (m.actuator_biastype == int(mujoco.mjtBias.mjBIAS_NONE)).all()
        and (m.actuator_dyntype == int(mujoco.mjtDyn.mjDYN_NONE)).all()
        and not m.actuator_forcelimited.any()
    )
    if not plain:
        raise ValueError("control_norm: an actuator's force is not its control (gain 1 motor)")
    return np.array(m.actuator_gear[:, 0], dtype=np.float64)


def mechanical_power(physics) -> float:
    """Σ_i |τ_i·q̇_i| over the actuators, in W, at the state after the step.

    actuator_force·actuator_velocity is the same product in actuator space (the gear cancels),
    so this is the absolute mechanical power each motor delivers or absorbs, summed: braking
    costs as much as driving, as for motors without regeneration.
    """
    return float(np.abs(physics.data.actuator_force * physics.data.actuator_velocity).sum())
