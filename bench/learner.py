"""Benchmark: learner updates/s at the cartpole preset, env steps/s of the acting loop, raw
dm_control steps/s, and Stable-Baselines3 SAC's gradient updates/s at the same batch and hidden
sizes, all measured in this one run on this machine.

    python bench/learner.py [--quick] [--seconds S] [--threads K] [--compile auto|on|off]

The comparison, printed before the numbers: both learners update on 128 transitions per
gradient step (ours: 32 sequences × 4 steps, the cartpole preset; SB3: batch_size 128), with
policy 100-100 and critic 200-200 (SB3: its twin Q networks of that size), on the same number of
torch threads (1 unless --threads). Per update ours also evaluates the target critic on 10
sampled actions (the preset's num_samples) at each of the 160 states (MPO's E-step and the
Retrace expectation), SAC on one.
Our updates are timed as the training loop runs them (metrics on every 10th update), with the
losses compiled by torch.compile as long runs do (``--compile off``: eager; the compile itself
happens in the warm-up, before any timing).

SB3 is installed by the bench into bench/.peers/sb3-venv (python -m venv + pip; torch, dm_control
and mujoco at our uv.lock's versions, for bench/sample_efficiency.py too). Its SAC trains
on a replay of random transitions with cartpole's observation and action sizes: a gradient
update's cost depends on those sizes, the batch and the networks, not on the physics. The
acting loop is Actor.collect + replay insert (policy forward, env step with task reward, original
reward and cost, transition bookkeeping); "raw" is the stock dm_control cartpole swing-up
stepped with random actions. The last line printed is one JSON object with updates_per_s,
sb3_updates_per_s, env_steps_per_s and raw_env_steps_per_s.
"""

from __future__ import annotations

import argparse
import atexit
import json
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
VENV = ROOT / "bench" / ".peers" / "sb3-venv"

SB3_SCRIPT = r"""
import json, sys, time
import numpy as np, torch, gymnasium as gym
from stable_baselines3 import SAC
obs_size, act_size, batch = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
pi, qf = json.loads(sys.argv[4]), json.loads(sys.argv[5])
torch.set_num_threads(int(sys.argv[6]))

class Dummy(gym.Env):
    observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_size,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (act_size,), np.float32)
    def reset(self, seed=None, options=None):
        return np.zeros(obs_size, np.float32), {}
    def step(self, a):
        return np.random.randn(obs_size).astype(np.float32), float(np.random.rand()), False, False, {}

model = SAC("MlpPolicy", Dummy(), batch_size=batch, learning_starts=2000, device="cpu",
            policy_kwargs=dict(net_arch=dict(pi=pi, qf=qf)), seed=0)
model.learn(total_timesteps=2000)  # fills the buffer with random transitions, no updates yet
model.train(gradient_steps=20, batch_size=batch)
print("ready", flush=True)
for line in sys.stdin:  # one timed slice per request, so the bench can interleave with ours
    n, start, seconds = 0, time.perf_counter(), float(line)
    while time.perf_counter() - start < seconds:
        model.train(gradient_steps=10, batch_size=batch)
        n += 10
    print(json.dumps({"updates": n, "seconds": time.perf_counter() - start}), flush=True)
"""


def locked_version(name: str) -> str:
    """The version of ``name`` in our uv.lock (without a local tag such as ``+cpu``)."""
    lock = tomllib.loads((ROOT / "uv.lock").read_text())
    return next(p["version"] for p in lock["package"] if p["name"] == name).split("+")[0]


SB3_PINNED = ("torch", "dm-control", "mujoco")
"""Installed into the SB3 venv at our uv.lock's versions: the same torch kernels and the same
physics (bench/sample_efficiency.py steps the real cartpole there) on both sides."""


def ensure_sb3() -> Path:
    """The venv's python, creating the venv and installing SB3 (and dm_control) on first use."""
    python = VENV / "bin" / "python"
    if not python.exists():
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    imports = "import stable_baselines3, dm_control"
    check = subprocess.run([str(python), "-c", imports], capture_output=True)
    if check.returncode != 0:
        # torch resolves to the machine's local CPU wheel (pip's find-links)
        pins = [f"{name}=={locked_version(name)}" for name in SB3_PINNED]
        pip = [str(python), "-m", "pip", "install", "-q", *pins, "stable-baselines3"]
        subprocess.run(pip, check=True)
    return python


class RawEnv:
    """The stock dm_control cartpole swing-up stepped with uniform random actions."""

    def __init__(self) -> None:
        import numpy as np
        from dm_control import suite

        self.env = suite.load("cartpole", "swingup", task_kwargs={"random": 0})
        self.spec = self.env.action_spec()
        self.rng = np.random.default_rng(0)
        self.env.reset()

    def run(self, seconds: float) -> tuple[int, float]:
        n, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            ts = self.env.step(self.rng.uniform(self.spec.minimum, self.spec.maximum))
            if ts.last():
                self.env.reset()
            n += 1
        return n, time.perf_counter() - start


def _timed(fn, seconds: float, chunk: int) -> tuple[int, float]:
    """Call fn() (which does ``chunk`` units of work) until ``seconds`` have passed."""
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        fn()
        n += chunk
    return n, time.perf_counter() - start


def interleave(a, b, seconds: float, slices: int) -> tuple[float, float]:
    """Rates of a and b (callables seconds -> (count, elapsed)) measured in alternating slices,
    so that the load of this shared machine drifts over both alike."""
    totals = [[0, 0.0], [0, 0.0]]
    for _ in range(slices):
        for i, fn in enumerate((a, b)):
            n, dt = fn(seconds / slices)
            totals[i][0] += n
            totals[i][1] += dt
    return totals[0][0] / totals[0][1], totals[1][0] / totals[1][1]


def start_sb3(env, cfg, threads: int):
    """SB3's SAC in its venv, ready to train; returns a callable seconds -> (updates, elapsed)."""
    proc = subprocess.Popen(
        [
            str(ensure_sb3()), "-c", SB3_SCRIPT, str(env.obs_size), str(env.action_size),
            str(cfg.batch_size * cfg.seq_len), json.dumps(list(cfg.policy_hidden)),
            json.dumps(list(cfg.critic_hidden)), str(threads),
        ],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert proc.stdin is not None and proc.stdout is not None
    if proc.stdout.readline().strip() != "ready":
        raise SystemExit("SB3 peer failed to start")
    atexit.register(proc.stdin.close)  # its request loop ends at EOF

    def run(seconds: float) -> tuple[int, float]:
        proc.stdin.write(f"{seconds}\n")
        proc.stdin.flush()
        out = json.loads(proc.stdout.readline())
        return out["updates"], out["seconds"]

    return run


def main() -> None:
    from trainer.config import COMPILE_MODES  # torch-free: the options come from the config

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="short measurements (within 45 s)")
    p.add_argument("--seconds", type=float, default=None, help="seconds per measurement")
    p.add_argument("--no-sb3", action="store_true", help="skip the SB3 comparison")
    p.add_argument("--threads", type=int, default=1, help="torch threads for both learners")
    p.add_argument(
        "--compile", default="auto", choices=COMPILE_MODES,
        help="the trainer's compile option (auto: on, as in runs of >= 50k steps)",
    )  # fmt: skip
    args = p.parse_args()
    if args.threads < 1:
        p.error("--threads: must be >= 1")
    seconds = args.seconds or (3.0 if args.quick else 20.0)  # per side of each comparison
    slices = max(3, min(int(seconds), 20))

    import torch

    from trainer.actor import Actor
    from trainer.config import TrainConfig
    from trainer.learner import timed_steps, wants_compile
    from trainer.loop import Trainer

    cfg = TrainConfig(
        task="cartpole-swingup", method="constrained", device="cpu", compile=args.compile
    )
    try:
        compiled = wants_compile(cfg)
    except ValueError as e:
        p.error(f"--{e}")
    trainer = Trainer(cfg, tracker=None)  # sets 1 torch thread, as trainer processes use
    torch.set_num_threads(args.threads)
    actor: Actor = trainer.actor  # type: ignore[assignment]
    batch = cfg.batch_size * cfg.seq_len
    pi, qf = "-".join(map(str, cfg.policy_hidden)), "-".join(map(str, cfg.critic_hidden))
    print(
        f"ours:    batch {cfg.batch_size} seqs x {cfg.seq_len} steps = {batch} transitions, "
        f"{cfg.num_samples} sampled actions/state, policy {pi}, critic {qf}, "
        f"{args.threads} thread(s), torch.compile {'on' if compiled else 'off'}"
    )
    if not args.no_sb3:
        print(f"SB3 SAC: batch {batch} transitions, policy {pi}, twin critics {qf}, "
              f"{args.threads} thread(s)")  # fmt: skip

    # Acting loop (policy forward, env step, replay insert, as the training loop does them)
    # against raw dm_control stepping, in alternating slices.
    def acting(sec: float) -> tuple[int, float]:
        def chunk() -> None:
            tr, _ = actor.collect(100)
            trainer.replay.add(tr)

        return _timed(chunk, sec, 100)

    raw_env = RawEnv()
    acting(0.2), raw_env.run(0.2)  # warm-up
    env_sps, raw = interleave(acting, raw_env.run, seconds, slices)

    learner = trainer.learner
    timed_steps(learner, 20)  # warm-up (and the compile, when on)
    compiled = learner.compiled is not None and learner.compiled.active  # False after a fallback

    def ours(sec: float) -> tuple[int, float]:
        return _timed(lambda: timed_steps(learner, 10), sec, 10)

    sb3 = None if args.no_sb3 else start_sb3(actor.env, cfg, args.threads)
    if sb3 is None:
        ups, sb3_ups = ours(seconds)[0] / seconds, None
    else:
        ups, sb3_ups = interleave(ours, sb3, seconds, slices)
    result = {
        "updates_per_s": round(ups, 1),
        "sb3_updates_per_s": None if sb3_ups is None else round(sb3_ups, 1),
        "ratio_to_sb3": None if sb3_ups is None else round(ups / sb3_ups, 3),
        "env_steps_per_s": round(env_sps, 1),
        "raw_env_steps_per_s": round(raw, 1),
        "env_vs_raw": round(env_sps / raw, 3),
        "batch_transitions": batch,
        "sb3_batch_transitions": None if sb3 is None else batch,
        "num_samples": cfg.num_samples,
        "policy_hidden": list(cfg.policy_hidden),
        "critic_hidden": list(cfg.critic_hidden),
        "threads": args.threads,
        "compiled": compiled,  # the compiled losses were in use when timed
    }
    print(f"learner: {ups:.1f} updates/s; acting loop {env_sps:.0f} steps/s; raw {raw:.0f}/s")
    if sb3_ups is not None:
        print(f"SB3 SAC: {sb3_ups:.1f} updates/s (ours / SB3 = {ups / sb3_ups:.2f})")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
