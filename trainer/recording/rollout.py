"""One evaluation episode → a Rerun recording (.rrd) and its raw states (.npz).

``EpisodeRecorder`` is handed to ``trainer.evaluate.run_episode``, which calls ``start`` after
the reset and ``record`` after every step; it only copies arrays (a few µs per step). After
the episode ``write_rrd`` sends everything as columns (one call per entity, not per step) on
the timelines ``step`` (0 … T−1) and ``sim_time`` (MuJoCo's time after the step, seconds).

``write_npz`` saves the episode's states in the recorded-rollout format the viser viewer
replays (``trainer.scene.rollout``, artifact kind "rollout-states"), with the critic's values
beside them for analysis.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr

from trainer.recording import blueprint, scene
from trainer.scene.rollout import Rollout, save_rollout


@dataclass
class Episode:
    """The arrays one recorded episode produced (see the module docstring for the .npz)."""

    time0: float
    qpos0: np.ndarray
    qvel0: np.ndarray
    time: list[float] = field(default_factory=list)
    qpos: list[np.ndarray] = field(default_factory=list)
    qvel: list[np.ndarray] = field(default_factory=list)
    xpos: list[np.ndarray] = field(default_factory=list)
    xquat: list[np.ndarray] = field(default_factory=list)
    obs: list[np.ndarray] = field(default_factory=list)
    """s_t, the observation the action was chosen on"""
    goal: list[np.ndarray] = field(default_factory=list)
    action: list[np.ndarray] = field(default_factory=list)
    """normalised action (critic space)"""
    env_action: list[np.ndarray] = field(default_factory=list)
    reward: list[float] = field(default_factory=list)
    cost: list[np.ndarray] = field(default_factory=list)
    final_obs: np.ndarray | None = None
    """s_T, the observation after the last step"""
    final_goal: np.ndarray | None = None

    def states(self) -> tuple[np.ndarray, np.ndarray]:
        """(obs, goal) of the T + 1 states s_0 … s_T."""
        obs = np.stack([*self.obs, self.final_obs])
        return obs, np.stack([*self.goal, self.final_goal])

    def __len__(self) -> int:
        return len(self.time)


class EpisodeRecorder:
    """Collects one episode's states, actions, rewards and costs while ``run_episode`` runs it."""

    def __init__(self) -> None:
        self.episode: Episode | None = None
        self.model: mujoco.MjModel | None = None
        self.seconds = 0.0
        """time spent in start/record (the recording's share of the episode)"""

    def start(self, env, step) -> None:  # TaskEnv, Step: no import cycle
        d = env.physics.data.ptr
        self.model = env.physics.model.ptr
        self.episode = Episode(float(d.time), d.qpos.copy(), d.qvel.copy())
        self._obs, self._goal = step.obs, env.goal  # env.goal: set_goal may follow the reset

    def record(self, env, action: np.ndarray, env_action: np.ndarray, step) -> None:
        """After one env step: `action` (normalised) was chosen on the previous observation."""
        t0 = time.perf_counter()
        ep, d = self.episode, env.physics.data.ptr
        assert ep is not None, "start() first"
        ep.obs.append(self._obs)
        ep.goal.append(self._goal)
        ep.action.append(action)
        ep.env_action.append(np.asarray(env_action, np.float32))
        ep.time.append(float(d.time))
        ep.qpos.append(d.qpos.copy())
        ep.qvel.append(d.qvel.copy())
        ep.xpos.append(d.xpos.copy())
        ep.xquat.append(d.xquat.copy())
        ep.reward.append(float(step.info.get("task_reward", step.reward)))
        ep.cost.append(step.costs)
        self._obs, self._goal = step.obs, step.goal
        ep.final_obs, ep.final_goal = step.obs, step.goal
        self.seconds += time.perf_counter() - t0


def actuator_names(model: mujoco.MjModel) -> list[str]:
    return [
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) or f"a{i}"
        for i in range(model.nu)
    ]


def _series(rec: rr.RecordingStream, path: str, values: np.ndarray, idx: list) -> None:
    rec.send_columns(path, indexes=idx, columns=rr.Scalars.columns(scalars=values))


def write_rrd(
    path: str | Path,
    ep: Episode,
    model: mujoco.MjModel,
    critic: dict[str, np.ndarray],
    cost_names: tuple[str, ...],
    recording_id: str,
    heatmap: tuple[np.ndarray, list[str], tuple[float, float]] | None = None,
    live_url: str | None = None,
) -> None:
    """Write the episode as a recording; also stream it to `live_url` (a gRPC proxy) if given.

    `critic` is ``CriticProbe.episode``'s output; `heatmap` (values [ny, nx], dim names,
    value range) is shown beside it as a static tensor.
    """
    rec = rr.RecordingStream("anycost", recording_id=recording_id)
    xpos = np.stack(ep.xpos)
    track, eye = scene.camera(model, xpos)
    bp = blueprint.rollout_blueprint("lambda" in critic, track, eye)
    sinks: list = [rr.FileSink(str(path))]
    if live_url:
        sinks.append(rr.GrpcSink(live_url))
    rec.set_sinks(*sinks, default_blueprint=bp)
    n = len(ep)
    idx = [
        rr.TimeColumn("step", sequence=np.arange(n)),
        rr.TimeColumn("sim_time", duration=np.asarray(ep.time)),
    ]
    scene.log_scene(rec, model)
    scene.send_body_poses(rec, model, xpos, np.stack(ep.xquat), idx)
    for i, name in enumerate(actuator_names(model)):
        _series(rec, f"series/action/{name}", np.stack(ep.env_action)[:, i], idx)
    _series(rec, "series/reward", np.asarray(ep.reward), idx)
    costs = np.stack(ep.cost)
    for k, name in enumerate(cost_names):
        _series(rec, f"series/cost/{name}", costs[:, k], idx)
        _series(rec, f"series/critic/q_c/{name}", critic["q_c"][:, k], idx)
    for key in ("q_r", "v_bar", "margin", "lambda"):
        if key in critic:
            _series(rec, f"series/critic/{key}", critic[key], idx)
    goal = np.stack(ep.goal)
    if goal.shape[1]:
        _series(rec, "series/goal/z", goal[:, 0], idx)
    if heatmap is not None:
        values, names, value_range = heatmap
        rec.log(
            blueprint.HEATMAP,
            rr.Tensor(values, dim_names=names, value_range=value_range),
            static=True,
        )
    rec.flush()
    rec.disconnect()


def _rows(first: float | np.ndarray, per_step: np.ndarray) -> np.ndarray:
    """[T+1, ...]: `first` for row 0 (the reset), then the T per-step values."""
    per_step = np.asarray(per_step, np.float64)
    head = np.broadcast_to(np.asarray(first, np.float64), per_step.shape[1:])[None]
    return np.concatenate([head, per_step])


def _last_nan(per_step: np.ndarray) -> np.ndarray:
    """[T+1, ...]: values at s_0 … s_{T-1}, NaN at s_T (nothing was done there)."""
    per_step = np.asarray(per_step, np.float64)
    return np.concatenate([per_step, np.full((1, *per_step.shape[1:]), np.nan)])


def write_npz(
    path: str | Path,
    ep: Episode,
    model: mujoco.MjModel,
    critic: dict[str, np.ndarray],
    state_lambda: np.ndarray,
    meta: dict,
) -> None:
    """The episode's states and signals for replay (``trainer.scene.rollout``'s format).

    `state_lambda` is λ = exp(λ') at the T + 1 states s_0 … s_T (NaN: the method has no λ);
    `meta` holds the task and the run's labels.
    """
    n = len(ep)
    costs = np.stack(ep.cost).astype(np.float64)
    _, goal = ep.states()
    nan = np.full(n, np.nan)
    meta = dict(meta)
    series = {
        "reward": _rows(0.0, np.asarray(ep.reward)), "cost": _rows(0.0, costs.sum(1)),
        "lambda": np.asarray(state_lambda, np.float64),
        "goal": goal[:, 0].astype(np.float64) if goal.shape[1] else np.full(n + 1, np.nan),
    }  # fmt: skip
    extras = {
        "costs": _rows(0.0, costs), "action": _last_nan(np.stack(ep.env_action)),
        "q_r": _last_nan(critic["q_r"]), "q_c": _last_nan(critic["q_c"]),
        "v_bar": _last_nan(critic.get("v_bar", nan)), "margin": _last_nan(critic.get("margin", nan)),
        "actuator_names": np.asarray(actuator_names(model)),
    }  # fmt: skip
    rollout = Rollout(
        _rows(ep.qpos0, np.stack(ep.qpos)), _rows(ep.qvel0, np.stack(ep.qvel)),
        _rows(ep.time0, np.asarray(ep.time)), series, meta.pop("task"),
        {**extras, **{k: np.asarray(v) for k, v in meta.items()}},
    )  # fmt: skip
    save_rollout(path, rollout)
