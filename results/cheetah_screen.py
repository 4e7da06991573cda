"""Screening a one-actor cheetah preset (issue 16) before Tables II and III are trained on it.

    uv run python results/cheetah_screen.py --variants minitaur cost_scale_300 [--steps 100000]
    uv run python results/cheetah_screen.py --report    # tabulate what has run so far

Every run is the constrained method at one fixed target (1 m/s, --target to change), one seed to
screen. A variant is a set of trainer options on top of the cheetah preset (VARIANTS below); runs
are sweeps of the jobs API on a server the script starts (results/runs.py), checkpointed and
resumed when the script starts again. The report lists each evaluation's velocity, overshoot
(v − target, the first 100 ms left out) and power (W) with sampled actions and with the policy
mean, the learner's λ and KL readings, and writes results/cheetah_screen.json and .md with the
command and the wall time of each run.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

from runs import RunBook, RunSpec, add_book_options, check_book_options

HERE = Path(__file__).resolve().parent
EXPERIMENT = "cheetah-screen"
SCALED = ["--cost-scale", "300", "--cost-loss-weight", "1.0"]
# Table IV's cartpole column for the policy steps (one actor's few updates need larger ones than
# the 100-actor Minitaur column's ε_μ 1e-4, ε_Σ 1e-6) and the critic rate that learned cartpole.
ONE_ACTOR = ["--epsilon", "0.1", "--epsilon-mean", "0.01", "--epsilon-cov", "0.00001",
             "--critic-lr", "0.001"]  # fmt: skip

VARIANTS: dict[str, tuple[str, list[str]]] = {
    "minitaur": ("the preset as filed: Table IV's Minitaur column, Q_c in W at weight 1", []),
    "cost_scale_300": ("cost heads learn Q_c / 300 (Q_c ≈ 4·10⁴ W-steps → ≈ 130, Q_r's size)",
                       SCALED),
    "one_actor+cost_scale_300": ("Table IV's cartpole ε's and critic_lr 1e-3, costs scaled",
                                 [*ONE_ACTOR, *SCALED]),
}  # fmt: skip
"""name → (what it tests, trainer options on top of the preset)"""

READINGS: list[str] = []
"""What the measurements say, written after reading the table (each figure from it)."""

CURVE_KEYS = tuple(
    f"eval/{p}/{k}" for p in ("sampled", "mean") for k in ("velocity", "overshoot",
                                                            "penalty_settled")
)  # fmt: skip
LEARNER_KEYS = ("lagrange/lambda_mean", "lagrange/frac_at_max", "mpo/kl_mean", "mpo/std_mean",
                "critic/loss")  # fmt: skip


def specs(variants: list[str], steps: int, seeds: int, eval_every: int, target: float,
          first_seed: int = 0) -> list[RunSpec]:  # fmt: skip
    out = []
    for seed in range(first_seed, first_seed + seeds):
        for name in variants:
            args = [
                "--task", "cheetah-velocity", "--method", "constrained", "--target", str(target),
                "--steps", str(steps), "--seed", str(seed), "--eval-every", str(eval_every),
                "--eval-episodes", "3", "--checkpoint-every", "10000",
                "--experiment", EXPERIMENT, *VARIANTS[name][1],
            ]  # fmt: skip
            out.append(RunSpec(f"{name}/seed{seed}", args, steps, {"variant": name, "seed": seed}))
    return out


def run_result(book: RunBook, key: str, run_id: int) -> dict:
    store = book.store
    run = store.get_run(run_id)
    series = store.read_series(run_id, list(CURVE_KEYS), max_points=None)[run_id]
    summary = store.metric_summary(run_id)
    curve: dict[int, dict[str, float]] = {}
    for k in CURVE_KEYS:
        for step, value in zip(series.get(k, {}).get("step", []),
                               series.get(k, {}).get("value", []), strict=True):  # fmt: skip
            curve.setdefault(int(step), {})[k.removeprefix("eval/")] = value
    wall = None
    if run.started_at and run.ended_at:
        wall = round((run.ended_at - run.started_at).total_seconds())
    steps = sorted(curve)
    return {
        "run": key, "run_id": run_id, "status": run.status, "wall_s": wall,
        "last_eval_step": steps[-1] if steps else None,
        "last": curve[steps[-1]] if steps else {},
        "curve": [{"step": s, **curve[s]} for s in steps],
        "learner": {k: summary[k]["latest"] for k in LEARNER_KEYS if k in summary},
    }  # fmt: skip


def _f(v: float | None, digits: int = 2) -> str:
    return "–" if v is None else f"{v:.{digits}f}"


def markdown(res: dict) -> str:
    lines = [
        f"# Cheetah preset screen, constrained at a fixed target of {res['target']:g} m/s "
        "(measured here)",
        "",
        "Commands (each trained some of the runs; `--report` tabulates them again):",
        "",
        *[f"    {c}" for c in res["commands"]],
        "",
        "v = average torso forward velocity (m/s), over = v − target, P = average power Σ|τ·q̇| "
        "(W); the first 100 ms of each episode are left out of all three (Tables II/III's "
        "protocol); 3 episodes per protocol at each evaluation.",
        "",
        "| variant | seed | steps | wall | sampled v / over / P | mean v / over / P | λ mean | "
        "λ'@max | KL_μ | σ |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in res["runs"]:
        last, lr = r["last"], r["learner"]
        wall = f"{r['wall_s'] / 60:.0f} min" if r["wall_s"] else "–"
        lines.append(
            f"| {r['variant']} | {r['seed']} | {r['last_eval_step']} | {wall} | "
            f"{_f(last.get('sampled/velocity'))} / {_f(last.get('sampled/overshoot'))} / "
            f"{_f(last.get('sampled/penalty_settled'), 0)} | "
            f"{_f(last.get('mean/velocity'))} / {_f(last.get('mean/overshoot'))} / "
            f"{_f(last.get('mean/penalty_settled'), 0)} | {_f(lr.get('lagrange/lambda_mean'))} | "
            f"{_f(lr.get('lagrange/frac_at_max'))} | {_f(lr.get('mpo/kl_mean'), 4)} | "
            f"{_f(lr.get('mpo/std_mean'), 3)} |"
        )
    lines += ["", "## Variants", ""]
    for name, (what, opts) in res["variants"].items():
        lines.append(f"- `{name}`: {what} (`{shlex.join(opts) or 'the preset'}`)")
    lines += ["", "## Curves (sampled velocity / power, per evaluation)", ""]
    for r in res["runs"]:
        pts = " ".join(
            f"{c['step'] // 1000}k:{_f(c.get('sampled/velocity'))}/"
            f"{_f(c.get('sampled/penalty_settled'), 0)}"
            for c in r["curve"]
        )
        lines.append(f"- {r['run']}: {pts}")
    if res["readings"]:
        lines += ["", "## Readings", "", *[f"- {x}" for x in res["readings"]]]
    return "\n".join(lines) + "\n"


def write_report(book: RunBook, command: str, target: float) -> None:
    path = HERE / "cheetah_screen.json"
    old = json.loads(path.read_text()) if path.exists() else {}
    commands = list(old.get("commands", []))
    if command not in commands and "--report" not in command:
        commands.append(command)
    by_key = {r["run"]: r for r in old.get("runs", [])}
    for key, run_id in book.runs().items():
        name = key.rsplit("/seed", 1)[0]
        if name in VARIANTS:
            by_key[key] = {**run_result(book, key, run_id), "variant": name,
                           "seed": int(key.rsplit("/seed", 1)[1])}  # fmt: skip
    res = {
        "target": target, "commands": commands,
        "variants": {k: list(v) for k, v in VARIANTS.items()
                     if any(r["variant"] == k for r in by_key.values())},
        "runs": sorted(by_key.values(), key=lambda r: (r["variant"], r["seed"])),
        "readings": READINGS,
    }  # fmt: skip
    path.write_text(json.dumps(res, indent=1) + "\n")
    (HERE / "cheetah_screen.md").write_text(markdown(res))
    print(markdown(res))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    ap.add_argument("--target", type=float, default=1.0, help="fixed target velocity (m/s)")
    add_book_options(
        ap, data_dir="~/.cache/anycost/cheetah_screen", steps=100_000, seeds=1, eval_every=20_000
    )
    a = ap.parse_args()
    check_book_options(a)
    book = RunBook(a.data_dir, EXPERIMENT, a.server, a.parallel)
    todo = specs(a.variants, a.steps, a.seeds, a.eval_every, a.target, a.first_seed)
    command = "uv run python results/cheetah_screen.py " + shlex.join(sys.argv[1:])
    start = time.time()
    with book.trained(todo, report_only=a.report):
        write_report(book, command, a.target)
        print(f"wall time {time.time() - start:.0f} s")


if __name__ == "__main__":
    main()
