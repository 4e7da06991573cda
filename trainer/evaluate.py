"""Evaluation as in the paper: the executed (sampled) policy and, beside it, the policy mean.

For every protocol: average per-step task reward and penalty (sum of the costs) over the full
episode and over its last half (Table I). For velocity tasks, Tables II and III's cells with the
first 100 ms left out ("to disregard transient behavior when starting from a stand-still"): the
per-step velocity overshoot, actual − target; the per-step penalty (`penalty_settled`); and the
actual velocity, which Table II reports in its unbounded (∞) row. For conditional policies all
of it for each target of a grid over the training range (Table III), plus the mean over the grid.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from trainer.actor import ActingPolicy
from trainer.config import TrainConfig
from trainer.diagnostics import penalty_gap
from trainer.tasks import TaskEnv

if TYPE_CHECKING:
    from trainer.diagnostics import DiagnosticsProbe
    from trainer.recording.rollout import EpisodeRecorder

PROTOCOLS = {"sampled": True, "mean": False}
"""Key segment → whether actions are sampled (the paper's protocol) or the policy mean."""


def run_episode(
    env: TaskEnv,
    policy: ActingPolicy,
    sample: bool,
    target: float | None = None,
    max_steps: int | None = None,
    observer: EpisodeRecorder | None = None,
    probe: DiagnosticsProbe | None = None,
) -> dict[str, float]:
    """One episode; per-step averages over the full episode and over its last half.

    An ``observer`` (trainer.recording) sees the state after the reset and after every step; a
    ``probe`` (trainer.diagnostics) every state, action and what followed.
    """
    step = env.reset()
    if target is not None:
        env.set_goal(target)
        step.goal = env.goal
    if observer is not None:
        observer.start(env, step)
    if probe is not None:
        probe.start(step)
    rewards, penalties = [], []
    velocities, targets = [], []  # velocity tasks, after the first 100 ms
    skip = math.ceil(0.1 / env.spec.control_timestep - 1e-9)  # first 100 ms left out
    while not step.last and (max_steps is None or len(rewards) < max_steps):
        action, _ = policy.act(step.obs, env.goal, sample=sample)
        env_action = policy.to_env(action)
        step = env.step(env_action)
        if observer is not None:
            observer.record(env, action, env_action, step)
        if probe is not None:
            probe.record(action, step)
        rewards.append(step.info.get("task_reward", step.reward))
        penalties.append(float(step.costs.sum()))
        if env.spec.velocity_task and len(rewards) > skip:
            velocities.append(step.info["velocity"])
            targets.append(step.info["target"])
    if probe is not None:
        probe.finish()
    half = len(rewards) // 2
    out = {
        "reward_full": float(np.mean(rewards)),
        "reward_last_half": float(np.mean(rewards[half:])),
        "penalty_full": float(np.mean(penalties)),
        "penalty_last_half": float(np.mean(penalties[half:])),
    }
    if env.spec.velocity_task and velocities:
        out["overshoot"] = float(np.mean(np.subtract(velocities, targets)))
        out["velocity"] = float(np.mean(velocities))
        out["penalty_settled"] = float(np.mean(penalties[skip:]))
    elif env.spec.velocity_task:  # an episode cut shorter than 100 ms: nothing settled to score
        out.update(overshoot=0.0, velocity=0.0, penalty_settled=0.0)
    return out


def _average(results: list[dict[str, float]]) -> dict[str, float]:
    return {k: float(np.mean([r[k] for r in results])) for k in results[0]}


def eval_targets(cfg: TrainConfig) -> list[float | None]:
    """The targets evaluated: a grid over target_range for conditional runs, else one (None)."""
    if cfg.target_range is None:
        return [None]
    lo, hi = cfg.target_range
    return [float(z) for z in np.linspace(lo, hi, cfg.eval_grid)]


def extra_targets(cfg: TrainConfig) -> list[float]:
    """Targets evaluated besides the grid (outside the range, say), not part of the averages."""
    grid = eval_targets(cfg)
    return [float(z) for z in cfg.eval_extra_targets if z not in grid]


def evaluate(
    env: TaskEnv,
    policy: ActingPolicy,
    cfg: TrainConfig,
    observer: EpisodeRecorder | None = None,
    probe: DiagnosticsProbe | None = None,
) -> dict[str, float]:
    """``cfg.eval_episodes`` episodes per protocol (and per target); namespaced ``eval/`` keys.

    ``observer`` records the first episode of the paper's protocol (sampled actions); ``probe``
    sees all of that protocol's episodes and adds its ``diag/`` metrics.
    """
    metrics: dict[str, float] = {}
    targets = eval_targets(cfg)
    extras = extra_targets(cfg)
    for proto, sample in PROTOCOLS.items():
        per_target = []
        for z in [*targets, *extras]:
            runs = []
            for _ in range(cfg.eval_episodes):
                scored = probe if sample else None
                runs.append(
                    run_episode(env, policy, sample, z, cfg.eval_max_steps, observer, scored)
                )
                observer = None  # only the first episode is recorded
            avg = _average(runs)
            if z not in extras:
                per_target.append(avg)
            if z is not None:
                metrics.update({f"eval/{proto}/z={z:g}/{k}": v for k, v in avg.items()})
        metrics.update({f"eval/{proto}/{k}": v for k, v in _average(per_target).items()})
    # Headline numbers: the paper's protocol (sampled actions), full episode.
    metrics["eval/reward"] = metrics["eval/sampled/reward_full"]
    metrics["eval/penalty"] = metrics["eval/sampled/penalty_full"]
    metrics.update(penalty_gap(metrics))
    if probe is not None:
        metrics.update(probe.metrics())
    return metrics
