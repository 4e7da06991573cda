"""A rollout recorded by the viewer itself, for replaying a run that has none on record.

The policy mean drives one episode from a reset; each state becomes a row of the rollout
format (``trainer.scene.rollout``), λ(s_t[, z]) from the checkpoint's critic.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from trainer.scene.rollout import SERIES, Rollout

if TYPE_CHECKING:
    from trainer.viewer.policy import ViewerPolicy


def record_rollout(policy: ViewerPolicy, steps: int, target: float | None = None) -> Rollout:
    """Run ``policy`` for one episode of at most ``steps`` steps, from a reset, and return what
    the replay viewer needs."""
    env = policy.env
    physics = env.physics
    step = env.reset()
    if target is not None:
        env.set_goal(target)
    rows: dict[str, list] = {k: [] for k in ("qpos", "qvel", "time", *SERIES)}

    def row(reward: float, cost: float) -> None:
        goal = env.goal
        rows["qpos"].append(physics.data.qpos.copy())
        rows["qvel"].append(physics.data.qvel.copy())
        rows["time"].append(float(physics.data.time))
        rows["reward"].append(reward)
        rows["cost"].append(cost)
        rows["lambda"].append(float(policy.probe.lam(step.obs, goal)))
        rows["goal"].append(float(goal[0]) if len(goal) else np.nan)

    row(0.0, 0.0)
    while not step.last and len(rows["qpos"]) <= steps:
        step = env.step(policy.act(step.obs, env.goal))
        row(step.info.get("task_reward", step.reward), float(step.costs.sum()))
    arrays = {k: np.asarray(v, np.float64) for k, v in rows.items()}
    return Rollout(
        arrays.pop("qpos"), arrays.pop("qvel"), arrays.pop("time"), arrays, env.spec.name
    )
