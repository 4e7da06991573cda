"""The measuring protocol that bench/sample_efficiency.py applies to both agents, ours and SB3's
SAC: how a policy is evaluated and how training time is clocked.

Evaluation: the stock dm_control cartpole swing-up, the policy's mean action (no sampling), and
the suite's return, the sum of the suite's own reward over the 1000-step episode (at most 1000).
Every evaluation builds a fresh environment from one seed, so that each evaluation of either
agent starts its episodes from the same initial states.

Time: wall-clock and CPU seconds of training only; the clock stops while a policy is evaluated.

This file imports only numpy and dm_control (and the standard library), so that the very same
code runs in our venv and in the SB3 venv (bench/sac_dmc.py imports it there by path).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping

import numpy as np

# No display: dm_control would otherwise try GLFW on import and warn; nothing here renders.
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "disable")

EVAL_SEED = 20_240
"""seed of the evaluation environment (its initial states), the same for both agents"""
EPISODES = 5


def suite_env(seed: int):
    """The stock suite task, its randomness (initial states) all from ``seed``."""
    from dm_control import suite

    return suite.load("cartpole", "swingup", task_kwargs={"random": seed})


def flat_obs(observation: Mapping[str, np.ndarray]) -> np.ndarray:
    """float32 vector in the suite's key order (position [x, cos θ, sin θ], velocity [ẋ, θ̇]):
    the order trainer/tasks/env.py flattens in, so our policy sees what it was trained on."""
    return np.concatenate([np.ravel(v) for v in observation.values()]).astype(np.float32)


def suite_returns(
    act: Callable[[np.ndarray], np.ndarray], episodes: int = EPISODES, seed: int = EVAL_SEED
) -> list[float]:
    """The suite's return of ``episodes`` episodes of ``act`` (flat observation → action).

    Actions are clipped to the action bounds, as our TaskEnv does during training (SB3's policy
    already acts within them).
    """
    env = suite_env(seed)
    spec = env.action_spec()
    returns = []
    for _ in range(episodes):
        ts, total = env.reset(), 0.0
        while not ts.last():
            action = np.clip(np.asarray(act(flat_obs(ts.observation))), spec.minimum, spec.maximum)
            ts = env.step(action)
            total += float(ts.reward)
        returns.append(total)
    return returns


class TrainingClock:
    """Wall and CPU seconds since ``start()``, less the time spent between pause() and resume()."""

    def __init__(self) -> None:
        self._wall = self._cpu = 0.0
        self._since: tuple[float, float] | None = None

    def start(self) -> None:
        self._since = (time.perf_counter(), time.process_time())

    resume = start

    def pause(self) -> None:
        assert self._since is not None, "pause() before start()"
        self._wall += time.perf_counter() - self._since[0]
        self._cpu += time.process_time() - self._since[1]
        self._since = None

    def seconds(self) -> tuple[float, float]:
        """(wall, cpu) seconds of training so far."""
        if self._since is None:
            return self._wall, self._cpu
        return (
            self._wall + time.perf_counter() - self._since[0],
            self._cpu + time.process_time() - self._since[1],
        )


def evaluate_point(
    step: int,
    act: Callable[[np.ndarray], np.ndarray],
    clock: TrainingClock,
    episodes: int = EPISODES,
) -> dict:
    """One point of a learning curve: the clock paused while ``act`` is evaluated."""
    clock.pause()
    wall, cpu = clock.seconds()
    start = time.perf_counter()
    returns = suite_returns(act, episodes)
    point = {
        "step": step,
        "return": round(float(np.mean(returns)), 2),
        "returns": [round(r, 2) for r in returns],
        "wall_s": round(wall, 2),
        "cpu_s": round(cpu, 2),
        "eval_s": round(time.perf_counter() - start, 2),
    }
    clock.resume()
    return point
