"""Fig. 4 on the cheetah: constrained-global (one λ for all states) against constrained (λ(s)) at
one fixed target, over training.

    uv run python results/fig4_cheetah.py [--target 1] [--steps 50000] [--seeds 1] [--parallel 2]
    uv run python results/fig4_cheetah.py --report     # redraw from the stored runs

(a) the evaluated velocity (sampled actions) against env steps, with the target; (b) the
reward–penalty trajectory: velocity against power at each evaluation; (c) the global λ against
the mean ± std of λ(s) over each logged batch (`lagrange/lambda_mean`, `lagrange/lambda_std`).
The paper's claim: the single λ swings between too slow and too fast while λ(s) tracks the bound
closely, at a slightly lower penalty and a lower λ. Writes results/fig4_cheetah.png, .json and
.md (command, wall time, steps reached, the reading). The dashboard's Compare view has the same
curves as its "Fig. 4a/b/c" view presets.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import statistics
import sys
import time
from pathlib import Path

from runs import RunBook, RunSpec, add_book_options, check_book_options, write_markdown

HERE = Path(__file__).resolve().parent
EXPERIMENT = "fig4-cheetah"
METHODS = ("constrained-global", "constrained")
EVAL_KEYS = ("eval/sampled/velocity", "eval/sampled/penalty_settled", "eval/sampled/overshoot")
LAMBDA_KEYS = ("lagrange/lambda_mean", "lagrange/lambda_std")


def specs(target: float, steps: int, seeds: int, eval_every: int, first_seed: int = 0):
    out = []
    for seed in range(first_seed, first_seed + seeds):
        for method in METHODS:
            args = ["--task", "cheetah-velocity", "--method", method, "--target", f"{target:g}",
                    "--steps", str(steps), "--seed", str(seed), "--eval-every", str(eval_every),
                    "--eval-episodes", "2", "--checkpoint-every", "10000",
                    "--experiment", EXPERIMENT]  # fmt: skip
            out.append(RunSpec(f"{method}/seed{seed}", args, steps, {"method": method}))
    return out


def curves(book: RunBook, run_id: int) -> dict[str, dict[str, list[float]]]:
    series = book.store.read_series(run_id, [*EVAL_KEYS, *LAMBDA_KEYS], max_points=None)[run_id]
    return {k: {"step": list(v.get("step", [])), "value": list(v.get("value", []))}
            for k, v in series.items()}  # fmt: skip


def _second_half(c: dict[str, list[float]]) -> list[float]:
    steps, values = c["step"], c["value"]
    if not steps:
        return []
    half = steps[-1] / 2
    # a diverged evaluation comes as the string "nan" / "inf": left out
    return [float(v) for s, v in zip(steps, values, strict=True)
            if s > half and isinstance(v, (int, float)) and math.isfinite(v)]  # fmt: skip


def reading(c: dict[str, dict[str, list[float]]]) -> dict[str, float | None]:
    """Second half of training: mean |overshoot| and its std (how much v swings around the
    target), mean power, mean λ."""
    over = _second_half(c.get("eval/sampled/overshoot", {"step": [], "value": []}))
    power = _second_half(c.get("eval/sampled/penalty_settled", {"step": [], "value": []}))
    lam = _second_half(c.get("lagrange/lambda_mean", {"step": [], "value": []}))
    mean = lambda xs: statistics.fmean(xs) if xs else None  # noqa: E731
    return {"mean_abs_overshoot": mean([abs(x) for x in over]),
            "overshoot_std": statistics.pstdev(over) if len(over) > 1 else None,
            "mean_power": mean(power), "mean_lambda": mean(lam)}  # fmt: skip


def draw(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b, c) = plt.subplots(1, 3, figsize=(14, 4))
    colours = {"constrained-global": "tab:orange", "constrained": "tab:blue"}
    for run in res["runs"]:
        col, cv = colours[run["method"]], run["curves"]
        label = f"{run['method']} (seed {run['seed']})"
        v, p = cv.get("eval/sampled/velocity"), cv.get("eval/sampled/penalty_settled")
        if v:
            a.plot([s / 1e3 for s in v["step"]], v["value"], "o-", color=col, label=label)
        if v and p:
            b.plot(p["value"], v["value"], "o-", color=col, label=label)
            b.annotate(f"{v['step'][-1] // 1000}k", (p["value"][-1], v["value"][-1]), fontsize=8)
        m, s = cv.get("lagrange/lambda_mean"), cv.get("lagrange/lambda_std")
        if m:
            x = [t / 1e3 for t in m["step"]]
            c.plot(x, m["value"], color=col, label=label)
            if s and run["method"] == "constrained" and len(s["value"]) == len(m["value"]):
                lo = [mu - sd for mu, sd in zip(m["value"], s["value"], strict=True)]
                hi = [mu + sd for mu, sd in zip(m["value"], s["value"], strict=True)]
                c.fill_between(x, lo, hi, color=col, alpha=0.25, lw=0)
    a.axhline(res["target"], color="k", ls="--", lw=1, label="target")
    a.set(title="(a) velocity (sampled actions)", xlabel="env steps [k]", ylabel="v [m/s]")
    b.axhline(res["target"], color="k", ls="--", lw=1)
    b.set(title="(b) reward against penalty", xlabel="power [W]", ylabel="v [m/s]")
    c.set(title="(c) λ: global, and λ(s) mean ± std", xlabel="env steps [k]", ylabel="λ",
          yscale="log")  # fmt: skip
    for ax in (a, b, c):
        ax.grid(alpha=0.3)
    a.legend(fontsize=8)
    fig.suptitle(f"Fig. 4 on cheetah-velocity, target {res['target']:g} m/s (measured here)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _f(v: float | None, digits: int = 2) -> str:
    return "–" if v is None else f"{v:.{digits}f}"


def markdown(res: dict) -> str:
    lines = [f"# Fig. 4 on cheetah-velocity at {res['target']:g} m/s (measured here)", "",
             f"Command: `{res['command']}` (wall time of this sitting: {res['wall_s']} s)", "",
             "![Fig. 4](fig4_cheetah.png)", "",
             "Second half of training, sampled actions (the paper protocol), first 100 ms left "
             "out:", "",
             "| run | steps | mean abs overshoot (m/s) | overshoot std | power (W) | mean λ |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for run in res["runs"]:
        r = run["reading"]
        lines.append(f"| {run['method']} seed {run['seed']} | {run['steps']} | "
                     f"{_f(r['mean_abs_overshoot'])} | {_f(r['overshoot_std'])} | "
                     f"{_f(r['mean_power'], 0)} | {_f(r['mean_lambda'], 1)} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--target", type=float, default=1.0)
    add_book_options(ap, data_dir="~/.cache/anycost/fig4", steps=50_000, seeds=1, eval_every=5000)
    a = ap.parse_args()
    check_book_options(a)
    if a.target <= 0:
        print("error: --target must be > 0", file=sys.stderr)
        sys.exit(2)
    book = RunBook(a.data_dir, EXPERIMENT, a.server, a.parallel)
    todo = specs(a.target, a.steps, a.seeds, a.eval_every, a.first_seed)
    command = "uv run python results/fig4_cheetah.py " + shlex.join(sys.argv[1:])
    start = time.time()
    with book.trained(todo, report_only=a.report):
        ran = book.runs(todo)
        runs = []
        for spec in todo:
            if spec.key not in ran:
                continue
            cv = curves(book, ran[spec.key])
            steps = max((s for k in EVAL_KEYS for s in cv.get(k, {}).get("step", [])), default=0)
            runs.append({"run": spec.key, "run_id": ran[spec.key], "method": spec.meta["method"],
                         "seed": int(spec.key.rsplit("seed", 1)[1]), "steps": steps,
                         "curves": cv, "reading": reading(cv)})  # fmt: skip
        res = {"command": command, "wall_s": round(time.time() - start), "target": a.target,
               "runs": runs}  # fmt: skip
        (HERE / "fig4_cheetah.json").write_text(json.dumps(res, indent=1) + "\n")
        draw(res, HERE / "fig4_cheetah.png")
        write_markdown(HERE / "fig4_cheetah.md", markdown(res))
        print(markdown(res))


if __name__ == "__main__":
    main()
