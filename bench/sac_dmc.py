"""Stable-Baselines3 SAC on the stock dm_control cartpole swing-up: the peer side of
bench/sample_efficiency.py, run by it in bench/.peers/sb3-venv (bench/learner.py's ensure_sb3).

    python bench/sac_dmc.py --steps N [--eval-every 10000] [--episodes 5] [--seed 0]

The environment is the suite's task behind a small gymnasium wrapper: the flat observation of
bench/eval_protocol.py, the action in [-1, 1], the suite's reward, and the 1000-step time limit
as a truncation (SAC bootstraps through it, as our trainer does). SAC's settings (SETTINGS) are
the SAC paper's (Haarnoja et al. 2018, "Soft Actor-Critic: off-policy maximum entropy deep RL
with a stochastic actor", Table 1: Adam 3e-4, batch 256, replay 1e6, two hidden layers of 256,
τ 0.005, γ 0.99, one gradient step per env step) with the learned temperature of its follow-up
("SAC algorithms and applications", target entropy −dim A), which are also SB3's defaults, and
5000 uniformly random steps before learning (SB3's default: 100), as state-based SAC code for
the DMC suite seeds its replay (e.g. pytorch_sac's num_seed_steps).

Protocol on stdin/stdout, so that the bench starts both agents at the same moment: the script
prints ``{"ready": true, …}`` (SB3's version and SETTINGS) once SAC is built, waits for one line
on stdin, trains, and after every ``--eval-every`` env steps prints one JSON curve point
(bench/eval_protocol.py evaluate_point); the last line is ``{"done": true}``. It exits as soon
as its stdin closes (the bench ended).
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import threading
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import gymnasium as gym  # only in the SB3 venv
import numpy as np
import torch
from eval_protocol import TrainingClock, evaluate_point, flat_obs, suite_env
from stable_baselines3 import SAC
from stable_baselines3 import __version__ as sb3_version
from stable_baselines3.common.callbacks import BaseCallback

SETTINGS = {
    "learning_rate": 3e-4,
    "buffer_size": 1_000_000,
    "learning_starts": 5_000,
    "batch_size": 256,
    "tau": 0.005,
    "gamma": 0.99,
    "train_freq": 1,
    "gradient_steps": 1,
    "ent_coef": "auto",
    "policy_kwargs": {"net_arch": [256, 256]},
}
"""SAC's hyperparameters (see the module docstring for where they come from)"""


class SuiteSwingUp(gym.Env):
    """dm_control's cartpole swing-up as a gymnasium env; all its randomness from ``seed``."""

    def __init__(self, seed: int) -> None:
        self.env = suite_env(seed)
        spec = self.env.action_spec()
        self.action_space = gym.spaces.Box(
            spec.minimum.astype(np.float32), spec.maximum.astype(np.float32), dtype=np.float32
        )
        size = sum(int(np.prod(s.shape)) for s in self.env.observation_spec().values())
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (size,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        return flat_obs(self.env.reset().observation), {}

    def step(self, action):
        ts = self.env.step(action)
        # The episode ends only at the time limit: a truncation, never a terminal state.
        return flat_obs(ts.observation), float(ts.reward), False, ts.last(), {}


class EvaluateEvery(BaseCallback):
    """Evaluates the policy mean (predict(deterministic=True)) every ``every`` env steps."""

    def __init__(self, every: int, episodes: int, clock: TrainingClock) -> None:
        super().__init__()
        self.every, self.episodes, self.clock = every, episodes, clock

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:

            def act(obs: np.ndarray) -> np.ndarray:
                return self.model.predict(obs, deterministic=True)[0]

            point = evaluate_point(self.num_timesteps, act, self.clock, self.episodes)
            print(json.dumps(point), flush=True)
        return True


def _exit_at_eof() -> None:
    """End this process when the bench's end of stdin closes: the bench keeps it open while it
    runs, so a bench that died or was killed leaves no SAC training on behind it."""
    sys.stdin.read()
    if not _finished.is_set():  # after the end it is the bench closing up, not dying
        os._exit(1)


_finished = threading.Event()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, required=True)
    p.add_argument("--eval-every", type=int, default=10_000)
    p.add_argument("--episodes", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    torch.set_num_threads(1)
    settings = copy.deepcopy(SETTINGS)  # SAC adds its own keys to policy_kwargs
    model = SAC("MlpPolicy", SuiteSwingUp(args.seed), seed=args.seed, device="cpu", **settings)
    print(json.dumps({"ready": True, "stable_baselines3": sb3_version, "settings": SETTINGS}))
    sys.stdout.flush()
    sys.stdin.readline()  # the bench says go
    threading.Thread(target=_exit_at_eof, daemon=True).start()
    clock = TrainingClock()
    clock.start()
    callback = EvaluateEvery(args.eval_every, args.episodes, clock)
    model.learn(total_timesteps=args.steps, callback=callback)
    _finished.set()
    print(json.dumps({"done": True}), flush=True)


if __name__ == "__main__":
    main()
