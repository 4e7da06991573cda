"""The recorded-rollout format: one ``.npz`` per episode (artifact kind ``"rollout-states"``).

Written by the trainer's recorder beside each recorded evaluation's ``.rrd``
(``trainer/recording/rollout.py``) and by the viser viewer when a run has none
(``trainer/viewer/record.py``); read by the viewer's replay mode. One row per state
t = 0 … T: row 0 the state after the reset, row t the state after step t − 1 (the ``.rrd``'s
step t − 1):

  qpos    float64[T+1, nq]   MjData.qpos
  qvel    float64[T+1, nv]   MjData.qvel
  time    float64[T+1]       MjData.time (s)
  reward  float64[T+1]       task reward of the step that led to row t (0 at t = 0)
  cost    float64[T+1]       sum of the costs of that step (0 at t = 0)
  lambda  float64[T+1]       λ(s_t[, z]) = exp(λ'), λ' clamped as the learner uses it
                             (``trainer.scene.probe``); NaN for methods without λ
  goal    float64[T+1]       the target z observed at t; NaN for non-conditional runs
  task    str                the task name (``trainer.task_specs``)

The trainer's recorder adds, for analysis (``Rollout.extras``; NaN where undefined, e.g. row T
has no action):

  costs [T+1, K]    that step's costs per term (0 at t = 0)
  action [T+1, nu]  the action taken at row t's state, in the env's units
  q_r, v_bar, margin [T+1], q_c [T+1, K]   Q_r(s_t, a_t), V̄_r, Q_r − V̄_r, Q_c(s_t, a_t)
  method, env_step, control_timestep, cost_names [K], actuator_names [nu]

Only ``qpos`` is required to replay; a missing series reads as NaN and ``time`` defaults to
t · control_timestep when the task is known.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SERIES = ("reward", "cost", "lambda", "goal")
ARTIFACT_KIND = "rollout-states"
_STATE = ("qpos", "qvel", "time", "task")


class RolloutError(ValueError):
    """A rollout file that is missing or does not follow the format above."""


@dataclass
class Rollout:
    qpos: np.ndarray
    qvel: np.ndarray
    time: np.ndarray
    series: dict[str, np.ndarray]
    """the SERIES, one value per row"""
    task: str | None
    extras: dict[str, np.ndarray] = field(default_factory=dict)
    """everything else the file holds (the recorder's analysis arrays)"""

    def __len__(self) -> int:
        return len(self.qpos)


def save_rollout(path: str | Path, rollout: Rollout) -> None:
    np.savez_compressed(
        path, qpos=rollout.qpos, qvel=rollout.qvel, time=rollout.time,
        task=np.array(rollout.task or ""), **rollout.series, **rollout.extras,
    )  # fmt: skip


def load_rollout(path: str | Path, control_timestep: float | None = None) -> Rollout:
    """Read and check a rollout; RolloutError naming what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise RolloutError(f"rollout {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except Exception as e:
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
    extras = {k: v for k, v in arrays.items() if k not in (*_STATE, *SERIES)}
    return Rollout(
        arrays["qpos"].astype(np.float64), qvel.astype(np.float64), time, series, task or None,
        extras,
    )  # fmt: skip
