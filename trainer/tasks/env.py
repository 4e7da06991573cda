"""TaskEnv: the trainer's view of one task, a dm_control Environment with costs and a goal.

It flattens observations to float32 (in the suite's own key order, documented in each task's
module), clips actions to their bounds, and returns a `Step` carrying the reward the run
optimises, the cost vector, the goal z and diagnostics. An episode ends with `last` after
`spec.episode_steps` steps; `discount` is 1.0 there too (a time limit, not a terminal), and
`reset()` must be called before stepping again.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from dm_control.rl import control

from trainer.task_specs import TaskSpec


@dataclass
class Step:
    obs: np.ndarray
    """float32[obs_size]"""
    goal: np.ndarray
    """float32[goal_size]: z for conditional tasks, else empty"""
    reward: float
    """task reward, or the suite's reward when reward_mode="original"; 0.0 on a first step"""
    costs: np.ndarray
    """float32[n_costs]; zeros on a first step"""
    first: bool
    last: bool
    discount: float
    info: dict = field(default_factory=dict)


class TaskEnv:
    """One environment instance; not thread-safe, one per actor."""

    def __init__(self, spec: TaskSpec, env: control.Environment, reward_mode: str) -> None:
        self.spec = spec
        self.reward_mode = reward_mode
        self._env = env
        self._task = env.task
        action_spec = env.action_spec()
        self.action_low = np.asarray(action_spec.minimum, dtype=np.float32)
        self.action_high = np.asarray(action_spec.maximum, dtype=np.float32)
        self._low = self.action_low.astype(np.float64)
        self._high = self.action_high.astype(np.float64)
        self.action_size = int(action_spec.shape[0])
        self.n_costs = len(spec.cost_names)
        self.goal_size = int(self._task.goal_size)
        # Flattening order = the suite's observation key order; each key gets a fixed slice.
        self._obs_slices, start = [], 0
        for key, array_spec in env.observation_spec().items():
            size = int(np.prod(array_spec.shape))
            self._obs_slices.append((key, slice(start, start + size)))
            start += size
        self.obs_size = start
        self._needs_reset = True

    @property
    def physics(self):
        return self._env.physics

    @property
    def goal(self) -> np.ndarray:
        return np.asarray(self._task.goal, dtype=np.float32)

    def set_goal(self, z: float) -> None:
        """Set z for the rest of the episode (conditional tasks); ValueError otherwise."""
        self._task.set_goal(z)

    def reset(self) -> Step:
        ts = self._env.reset()
        self._needs_reset = False
        task_reward = self._task.get_task_reward(self._env.physics)
        info = {"task_reward": 0.0, "original_reward": 0.0}
        costs = np.zeros(self.n_costs, dtype=np.float32)
        return self._make_step(ts.observation, 0.0, costs, True, False, 1.0, info, task_reward)

    def step(self, action: np.ndarray) -> Step:
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (at the start and after a last step)")
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self._low.shape or not np.isfinite(action).all():
            raise ValueError(
                f"action must be {self.action_size} finite numbers, got shape {action.shape}"
            )
        ts = self._env.step(np.minimum(np.maximum(action, self._low), self._high))
        last = ts.last()
        self._needs_reset = last
        task_reward, original = self._task.last_rewards  # computed once, for ts.reward
        info = {"task_reward": task_reward, "original_reward": original}
        costs = np.asarray(self._task.get_cost(self._env.physics), dtype=np.float32)
        return self._make_step(
            ts.observation, ts.reward, costs, False, last, ts.discount, info, task_reward
        )

    def _make_step(self, observation, reward, costs, first, last, discount, info, task_reward):
        if self.spec.velocity_task:
            info["velocity"] = task_reward  # the task reward of a velocity task is the velocity
            info["target"] = self._task.target
        obs = np.empty(self.obs_size, dtype=np.float32)
        for key, where in self._obs_slices:
            obs[where] = observation[key]
        return Step(obs, self.goal, float(reward), costs, first, last, float(discount), info)
