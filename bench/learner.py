"""Benchmark: learner updates/s at the cartpole preset, env steps/s of the acting loop, raw
dm_control steps/s, and Stable-Baselines3 SAC's gradient updates/s at the same batch and hidden
sizes, all measured in this one run on this machine.

    python bench/learner.py [--quick] [--seconds S]

SB3 is installed by the bench into bench/.peers/sb3-venv (python -m venv + pip). Its SAC trains
on a replay of random transitions with cartpole's observation and action sizes: a gradient
update's cost depends on those sizes, the batch and the networks, not on the physics. The last
line printed is one JSON object with updates_per_s, sb3_updates_per_s, env_steps_per_s and
raw_env_steps_per_s.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
VENV = ROOT / "bench" / ".peers" / "sb3-venv"

SB3_SCRIPT = r"""
import json, sys, time
import numpy as np, torch, gymnasium as gym
from stable_baselines3 import SAC
torch.set_num_threads(1)
obs_size, act_size, batch, seconds = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
pi, qf = json.loads(sys.argv[5]), json.loads(sys.argv[6])

class Dummy(gym.Env):
    observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_size,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (act_size,), np.float32)
    def reset(self, seed=None, options=None):
        return np.zeros(obs_size, np.float32), {}
    def step(self, a):
        return np.random.randn(obs_size).astype(np.float32), float(np.random.rand()), False, False, {}

model = SAC("MlpPolicy", Dummy(), batch_size=batch, learning_starts=0, device="cpu",
            policy_kwargs=dict(net_arch=dict(pi=pi, qf=qf)), seed=0)
model.learn(total_timesteps=2000)  # fills the buffer with random transitions
model.train(gradient_steps=20, batch_size=batch)
n, start = 0, time.perf_counter()
while time.perf_counter() - start < seconds:
    model.train(gradient_steps=20, batch_size=batch)
    n += 20
print(json.dumps({"sb3_updates_per_s": n / (time.perf_counter() - start)}))
"""


def ensure_sb3() -> Path:
    """The venv's python, creating the venv and installing SB3 on first use."""
    python = VENV / "bin" / "python"
    if not python.exists():
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    check = subprocess.run([str(python), "-c", "import stable_baselines3"], capture_output=True)
    if check.returncode != 0:
        # torch==2.13.0 resolves to the machine's local CPU wheel (pip's find-links)
        pip = [str(python), "-m", "pip", "install", "-q", "torch==2.13.0", "stable-baselines3"]
        subprocess.run(pip, check=True)
    return python


def raw_env_steps_per_s(seconds: float) -> float:
    import numpy as np
    from dm_control import suite

    env = suite.load("cartpole", "swingup", task_kwargs={"random": 0})
    spec = env.action_spec()
    rng = np.random.default_rng(0)
    env.reset()
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        ts = env.step(rng.uniform(spec.minimum, spec.maximum))
        if ts.last():
            env.reset()
        n += 1
    return n / (time.perf_counter() - start)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="short measurements (within 45 s)")
    p.add_argument("--seconds", type=float, default=None, help="seconds per measurement")
    p.add_argument("--no-sb3", action="store_true", help="skip the SB3 comparison")
    args = p.parse_args()
    seconds = args.seconds or (4.0 if args.quick else 20.0)

    import torch

    from trainer.actor import Actor
    from trainer.config import TrainConfig
    from trainer.learner import timed_steps
    from trainer.loop import Trainer

    torch.set_num_threads(1)
    cfg = TrainConfig(task="cartpole-swingup", method="constrained", device="cpu")
    trainer = Trainer(cfg, tracker=None)
    actor: Actor = trainer.actor  # type: ignore[assignment]

    # Acting loop: policy forward, env step and replay insert, as the training loop does them.
    actor.collect(100)
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        tr, _ = actor.collect(100)
        trainer.replay.add(tr)
        n += 100
    env_sps = n / (time.perf_counter() - start)

    learner = trainer.learner
    timed_steps(learner, 20)  # warm-up
    n_updates, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        timed_steps(learner, 10)
        n_updates += 10
    ups = n_updates / (time.perf_counter() - start)
    raw = raw_env_steps_per_s(seconds)
    result = {
        "updates_per_s": round(ups, 1),
        "env_steps_per_s": round(env_sps, 1),
        "raw_env_steps_per_s": round(raw, 1),
        "env_vs_raw": round(env_sps / raw, 3),
        "batch_transitions": cfg.batch_size * cfg.seq_len,
        "num_samples": cfg.num_samples,
        "policy_hidden": list(cfg.policy_hidden),
        "critic_hidden": list(cfg.critic_hidden),
    }
    print(f"learner: {ups:.1f} updates/s; acting loop {env_sps:.0f} steps/s; raw {raw:.0f}/s")
    if not args.no_sb3:
        python = ensure_sb3()
        env = actor.env
        out = subprocess.run(
            [
                str(python), "-c", SB3_SCRIPT, str(env.obs_size), str(env.action_size),
                str(cfg.batch_size * cfg.seq_len), str(seconds),
                json.dumps(list(cfg.policy_hidden)), json.dumps(list(cfg.critic_hidden)),
            ],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        result.update(json.loads(out.stdout.strip().splitlines()[-1]))
        print(f"SB3 SAC: {result['sb3_updates_per_s']:.1f} updates/s")
    else:
        result["sb3_updates_per_s"] = None
    print(json.dumps(result))


if __name__ == "__main__":
    main()
