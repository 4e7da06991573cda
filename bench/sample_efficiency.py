"""Benchmark: env steps and training wall time to a suite return of 800 on cartpole swing-up, our
agent (``--method original``) against Stable-Baselines3 SAC, side by side in one run.

    python bench/sample_efficiency.py [--quick | --steps N] [--seed S] [--no-sac]

Both agents learn from the suite's own reward (ours: ``--method original``, the cartpole preset
otherwise as it stands; SAC: bench/sac_dmc.py, whose docstring says where its settings come
from), each on one torch thread in its own process (ours here, SAC in bench/.peers/sb3-venv,
installed on first use by bench/learner.py's ensure_sb3), started at the same moment. Every
``--eval-every`` env steps (10k) each is evaluated by the same code (bench/eval_protocol.py):
the stock suite task, the policy mean, ``--eval-episodes`` (≥ 5) episodes from the same initial
states, score = the mean suite return (the sum of the suite's reward over 1000 steps).

Times are training time only: each side's clock runs from the common start and stops while it
evaluates, so wall_s (and cpu_s, its process's CPU seconds) leave evaluation out; our agent's
torch.compile (on for runs ≥ 50k steps, as in long runs) is inside its time. ``*_steps_to_800``
is the first evaluation step whose mean return is ≥ 800 (null if none), ``*_wall_s_to_800`` the
training wall time at that point. Progress lines come first; the last line is one JSON object
with those four figures, ``target_met`` (ours reached 800 in no more steps and no more wall
time than SAC) and both curves. ``--quick`` stops at 30k steps.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
from pathlib import Path
from typing import NoReturn

# One thread for every numeric library, in this process and in SAC's (which inherits this).
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH.parent))
sys.path.insert(0, str(BENCH))

from eval_protocol import EPISODES, TrainingClock, evaluate_point  # noqa: E402

THRESHOLD = 800.0
"""suite return counted as solved (the key names say 800)"""
QUICK_STEPS = 30_000
DEFAULT_STEPS = 100_000
MAX_STEPS = 10_000_000
"""env steps: 10x the SAC replay, days of training here"""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line and exit code 2, as the trainer's CLI
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(2)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = _Parser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help=f"stop at {QUICK_STEPS} env steps")
    p.add_argument("--steps", type=int, help=f"env steps per agent (default {DEFAULT_STEPS})")
    p.add_argument("--eval-every", type=int, default=10_000, help="env steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=EPISODES, help="episodes per evaluation")
    p.add_argument("--seed", type=int, default=0, help="seed of both agents")
    p.add_argument("--no-sac", action="store_true", help="train ours only (SAC's keys null)")
    p.add_argument(
        "--set", action="append", default=[], metavar="FIELD=VALUE", dest="overrides",
        help="a trainer config field for our agent on top of the preset (repeatable; lists as "
        "a,b), to screen a candidate against the preset on the same protocol",
    )  # fmt: skip
    args = p.parse_args(argv)
    if args.quick and args.steps is not None:
        p.error("--quick and --steps: give one (--quick is --steps 30000)")
    if args.steps is None:
        args.steps = QUICK_STEPS if args.quick else DEFAULT_STEPS
    if not 0 < args.steps <= MAX_STEPS or args.eval_every <= 0:
        p.error(f"--steps and --eval-every: must be > 0 (--steps at most {MAX_STEPS})")
    if args.steps % args.eval_every:
        p.error(f"--steps {args.steps}: must be a multiple of --eval-every {args.eval_every}")
    if not EPISODES <= args.eval_episodes <= 1000:
        p.error(
            f"--eval-episodes: must be in [{EPISODES}, 1000] ({EPISODES}: the protocol's minimum)"
        )
    if not 0 <= args.seed < 2**31:
        p.error("--seed: must be in [0, 2**31)")
    args.overrides = parse_overrides(args.overrides, p)
    return args


def parse_overrides(items: list[str], p: _Parser) -> dict[str, object]:
    """``FIELD=VALUE`` pairs as TrainConfig keyword arguments, checked by TrainConfig itself so
    a bad one is one line naming the field, not a traceback at the first evaluation."""
    from pydantic import ValidationError

    from trainer.config import TrainConfig

    out: dict[str, object] = {}
    for item in items:
        field, sep, value = item.partition("=")
        field = field.strip().replace("-", "_")
        if not sep or not field:
            p.error(f"--set {item!r}: expected FIELD=VALUE")
        if field in ("task", "method", "steps", "seed", "actors", "device"):
            p.error(f"--set {field}: fixed by the benchmark's protocol")
        out[field] = value.split(",") if "," in value else value
    try:
        TrainConfig(task="cartpole-swingup", method="original", **out)
    except ValidationError as e:
        err = e.errors()[0]
        where = ".".join(str(x) for x in err["loc"]) or "config"
        p.error(f"--set {where}: {err['msg']}")
    return out


def steps_to(curve: list[dict], threshold: float = THRESHOLD) -> tuple[int | None, float | None]:
    """(env step, training wall s) of the first point whose mean return reaches ``threshold``."""
    for point in curve:
        if point["return"] >= threshold:
            return point["step"], point["wall_s"]
    return None, None


def _progress(name: str, point: dict) -> None:
    print(
        f"{name:4s} step {point['step']:>7d}: suite return {point['return']:7.1f} "
        f"(min {min(point['returns']):.1f}) | training {point['wall_s']:.0f} s wall, "
        f"{point['cpu_s']:.0f} s CPU",
        flush=True,
    )


class SacPeer:
    """bench/sac_dmc.py in the SB3 venv; its curve points are collected by a reader thread."""

    def __init__(self, args: argparse.Namespace) -> None:
        from learner import ensure_sb3

        cmd = [
            str(ensure_sb3()), str(BENCH / "sac_dmc.py"), "--steps", str(args.steps),
            "--eval-every", str(args.eval_every), "--episodes", str(args.eval_episodes),
            "--seed", str(args.seed),
        ]  # fmt: skip
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert self.proc.stdin is not None and self.proc.stdout is not None
        try:
            self.about = json.loads(self.proc.stdout.readline())  # SB3's version, SAC's settings
        except json.JSONDecodeError:
            self.about = {}
        if not self.about.get("ready"):
            raise SystemExit("SB3 SAC failed to start (its error is above)")
        self.curve: list[dict] = []
        self.done = False
        self._reader = threading.Thread(target=self._read, daemon=True)

    def go(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write("go\n")
        self.proc.stdin.flush()  # and kept open: SAC exits when it closes (bench/sac_dmc.py)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            try:
                msg = json.loads(line)
            except json.JSONDecodeError:  # a library's stray print: pass it on
                print(f"SAC: {line.rstrip()}", flush=True)
                continue
            if msg.get("done"):
                self.done = True
            else:
                self.curve.append(msg)
                _progress("SAC", msg)

    def wait(self) -> list[dict]:
        self._reader.join()
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        if self.proc.wait() != 0 or not self.done:
            raise SystemExit(f"SB3 SAC exited with code {self.proc.returncode} before the end")
        return self.curve


def train_ours(args: argparse.Namespace, go=lambda: None) -> tuple[list[dict], bool]:
    """Our agent, trained in this process as Trainer.run() trains it (one in-process actor, the
    same collect-and-update step), with our evaluation in place of the trainer's; its curve and
    whether torch.compile was in use. ``go`` is called at the moment training starts."""
    import numpy as np

    from trainer.config import TrainConfig
    from trainer.loop import Trainer

    cfg = TrainConfig(
        task="cartpole-swingup", method="original", steps=args.steps, seed=args.seed,
        actors=1, device="cpu", **args.overrides,
    )  # fmt: skip
    trainer = Trainer(cfg, tracker=None)  # one torch thread, as trainer processes use
    policy = trainer.eval_policy  # the CPU copy the trainer's own evaluation acts with
    no_goal = np.zeros(0, np.float32)

    def act(obs: np.ndarray) -> np.ndarray:
        return policy.to_env(policy.act(obs, no_goal, sample=False)[0])

    curve: list[dict] = []
    clock = TrainingClock()
    go()
    clock.start()
    for step in range(args.eval_every, args.steps + 1, args.eval_every):
        while trainer.env_steps < step:
            trainer._collect_inprocess()  # what Trainer.run() does per env step with one actor
        policy.load(trainer.learner.policy_weights())
        curve.append(evaluate_point(step, act, clock, args.eval_episodes))
        _progress("ours", curve[-1])
    compiled = trainer.learner.compiled is not None and trainer.learner.compiled.active
    return curve, compiled


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    print(
        f"cartpole swing-up, {args.steps} env steps each, evaluated every {args.eval_every} "
        f"({args.eval_episodes} episodes, policy mean, suite return); seed {args.seed}; "
        f"ours: --method original{''.join(f' --set {k}={v}' for k, v in args.overrides.items())}"
        f"{'' if args.no_sac else '; SB3 SAC beside it'}",
        flush=True,
    )
    sac = None if args.no_sac else SacPeer(args)
    try:
        ours, compiled = train_ours(args, go=sac.go if sac else lambda: None)
        sac_curve = sac.wait() if sac else None
    except BaseException:
        if sac is not None and sac.proc.poll() is None:
            sac.proc.kill()  # not left training alone after ours failed or was interrupted
        raise
    ours_steps, ours_wall = steps_to(ours)
    sac_steps, sac_wall = steps_to(sac_curve) if sac_curve is not None else (None, None)
    met = None
    if sac_curve is not None:
        met = ours_steps is not None and (
            sac_steps is None or (ours_steps <= sac_steps and ours_wall <= sac_wall)
        )
    result = {
        "ours_steps_to_800": ours_steps,
        "sac_steps_to_800": sac_steps,
        "ours_wall_s_to_800": ours_wall,
        "sac_wall_s_to_800": sac_wall,
        "target_met": met,
        "threshold": THRESHOLD,
        "steps": args.steps,
        "eval_every": args.eval_every,
        "eval_episodes": args.eval_episodes,
        "seed": args.seed,
        "ours_overrides": args.overrides,
        "ours_compiled": compiled,
        "sac": None if sac is None else {k: v for k, v in sac.about.items() if k != "ready"},
        "curves": {"ours": ours, "sac": sac_curve},
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
