"""The recorded-rollout format the replay viewer reads, and a recorder that writes it.

A rollout is one ``.npz`` file (artifact kind ``"rollout-states"``, saved beside the episode's
``.rrd``) with one row per step t = 0 … T, row 0 being the state after reset:

  qpos    float64[T+1, nq]   MjData.qpos
  qvel    float64[T+1, nv]   MjData.qvel
  time    float64[T+1]       MjData.time (s)
  reward  float64[T+1]       task reward of the step that led to row t (0 at t = 0)
  cost    float64[T+1]       sum of the costs of that step (0 at t = 0)
  lambda  float64[T+1]       λ(s_t[, z]) from the critic; NaN for methods without λ
  goal    float64[T+1]       the target z observed at t; NaN for non-conditional runs
  task    str                the task name (``trainer.task_specs``)

Only ``qpos`` is required to replay; a missing series reads as NaN and ``time`` defaults to
t · control_timestep when the task is known.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

SERIES = ("reward", "cost", "lambda", "goal")
ARTIFACT_KIND = "rollout-states"


class RolloutError(ValueError):
    """A rollout file that is missing or does not follow the format above."""


@dataclass
class Rollout:
    qpos: np.ndarray
    qvel: np.ndarray
    time: np.ndarray
    series: dict[str, np.ndarray]
    task: str | None

    def __len__(self) -> int:
        return len(self.qpos)


def save_rollout(path: str | Path, rollout: Rollout) -> None:
    np.savez_compressed(
        path, qpos=rollout.qpos, qvel=rollout.qvel, time=rollout.time,
        task=np.array(rollout.task or ""), **rollout.series,
    )  # fmt: skip


def load_rollout(path: str | Path, control_timestep: float | None = None) -> Rollout:
    """Read and check a rollout; RolloutError naming what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise RolloutError(f"rollout {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except Exception as e:  # noqa: BLE001 - not an npz at all
        raise RolloutError(f"rollout {path} is not an .npz file: {e}") from None
    if "qpos" not in arrays or arrays["qpos"].ndim != 2 or len(arrays["qpos"]) == 0:
        raise RolloutError(f"rollout {path}: needs a non-empty 2-D array 'qpos'")
    n = len(arrays["qpos"])
    qvel = arrays.get("qvel", np.zeros((n, 0)))
    dt = control_timestep or 1.0
    time = arrays.get("time", np.arange(n) * dt).astype(np.float64)
    series = {k: arrays.get(k, np.full(n, np.nan)).astype(np.float64) for k in SERIES}
    for name, arr in (("qvel", qvel), ("time", time), *series.items()):
        if len(arr) != n:
            raise RolloutError(f"rollout {path}: '{name}' has {len(arr)} rows, qpos has {n}")
    task = str(arrays["task"]) if "task" in arrays else None
    return Rollout(
        arrays["qpos"].astype(np.float64), qvel.astype(np.float64), time, series, task or None
    )


def record_rollout(policy, steps: int, target: float | None = None) -> Rollout:
    """Run ``policy`` (a ``trainer.viewer.policy.ViewerPolicy``) for one episode of at most
    ``steps`` steps, from a reset, and return what the replay viewer needs."""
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
        rows["lambda"].append(float(policy.lam(step.obs, goal)))
        rows["goal"].append(float(goal[0]) if len(goal) else np.nan)

    row(0.0, 0.0)
    while not step.last and len(rows["qpos"]) <= steps:
        step = env.step(policy.act(step.obs, env.goal))
        row(step.info.get("task_reward", step.reward), float(step.costs.sum()))
    arrays = {k: np.asarray(v, np.float64) for k, v in rows.items()}
    return Rollout(
        arrays.pop("qpos"), arrays.pop("qvel"), arrays.pop("time"), arrays, env.spec.name
    )
