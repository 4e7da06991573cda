"""Table I, cartpole swing-up: constrained (per-step reward ≥ 0.9) vs unconstrained vs original.

    uv run python results/table1_cartpole.py [--steps 300000] [--seeds 2] [--parallel 2]
    uv run python results/table1_cartpole.py --report     # write the table from what has run so far
    uv run python results/table1_cartpole.py --extra-bounds 0.6   # + constrained runs at r̄ = 0.6

``--extra-bounds`` adds supplementary constrained columns at other per-step bounds (not in the
paper's table): at a bound the agent reaches within the step budget, λ(s) leaves its upper clamp
and the run shows the cost-minimising phase that r̄ = 0.9 only reaches late.

Each column is one sweep of the jobs API (grid: the seeds) on an `anycost serve` the script starts
on --data-dir, or on --server; its dashboard shows the runs while they train (results/runs.py).
Runs are resumed from their checkpoints when the script is started again (Ctrl-C stops them with a
checkpoint). It writes results/table1_cartpole.json and .md with what was measured: the steps each
run reached are part of the result, and runs that have not finished are labelled as such.
"""

from __future__ import annotations

import argparse
import json
import shlex
import statistics
import sys
import time
from pathlib import Path

from paper import table1
from runs import RunBook, RunSpec

HERE = Path(__file__).resolve().parent
METHODS = ("constrained", "unconstrained", "original")
PAPER = table1("cartpole-swingup")  # method → window → (reward, penalty)
PROTOCOLS = {"sampled": "the paper's protocol: sampled (executed) actions", "mean": "policy mean"}


def column(bound: float) -> str:
    """The name of a supplementary constrained column at per-step bound ``bound``."""
    return f"constrained (r̄={bound:g})"


def specs(
    steps: int,
    seeds: int,
    eval_every: int,
    eval_episodes: int,
    extra_bounds: list[float] = (),
    methods: tuple[str, ...] = METHODS,
) -> list[RunSpec]:
    """One spec per (column, seed): the paper's methods (all three unless `methods` picks some),
    then the extra bounds."""
    columns = [(m, m, 0.9 if m == "constrained" else None, m) for m in methods]
    columns += [(column(b), "constrained", b, f"constrained-r{b:g}") for b in extra_bounds]
    out = []
    for seed in range(seeds):
        for col, method, bound, key in columns:
            args = [
                "--task",
                "cartpole-swingup",
                "--method",
                method,
                "--steps",
                str(steps),
                "--seed",
                str(seed),
                "--eval-every",
                str(eval_every),
                "--eval-episodes",
                str(eval_episodes),
                "--checkpoint-every",
                "10000",
                "--experiment",
                "table1-cartpole",
            ]
            if bound is not None:
                args += ["--bound", str(bound)]
            out.append(RunSpec(f"{key}/seed{seed}", args, steps, {"column": col, "seed": seed}))
    return out


LEARNER_KEYS = (
    "num_samples", "batch_size", "seq_len", "policy_lr", "critic_lr", "epsilon_mean",
    "epsilon_cov", "epsilon_cov_final", "epsilon_cov_after", "policy_lr_final", "policy_lr_after",
    "policy_lr_kl_adapt", "retrace", "cost_loss_weight", "compile",
)  # fmt: skip
"""Hyperparameters the table is labelled with: presets change between sittings."""


def learner_config(configs: list[dict]) -> dict:
    """The runs' values of LEARNER_KEYS; a key whose value differs between runs lists them all
    (keys a run's config predates are left out)."""
    out: dict = {}
    for key in LEARNER_KEYS:
        unique: list = []
        for value in (c[key] for c in configs if key in c):
            if value not in unique:
                unique.append(value)
        if unique:
            out[key] = unique[0] if len(unique) == 1 else unique
    return out


def report(book: RunBook, all_specs: list[RunSpec], command: str, wall_s: float) -> dict:
    result: dict = {}
    per_run = []
    ids = book.runs(all_specs)
    all_specs = [s for s in all_specs if s.key in ids]  # a job not started yet has no run
    # One read of each run's metric summaries: its last evaluation and its λ phase come from it.
    summaries = {s.key: book.store.metric_summary(ids[s.key]) for s in all_specs}
    for proto in PROTOCOLS:
        table = {}
        for method in dict.fromkeys(s.meta["column"] for s in all_specs):
            evals = [(s, summaries[s.key]) for s in all_specs if s.meta["column"] == method]
            evals = [(s, e) for s, e in evals if f"eval/{proto}/reward_full" in e]
            if not evals:
                continue
            cell = {}
            for window in ("full", "last_half"):
                cell[window] = {
                    q: statistics.fmean(e[f"eval/{proto}/{q}_{window}"]["latest"] for _, e in evals)
                    for q in ("reward", "penalty")
                }
            cell["seeds"] = len(evals)
            cell["eval_steps"] = [e[f"eval/{proto}/reward_full"]["step"] for _, e in evals]
            table[method] = cell
        result[proto] = table
    configs = []
    for s in all_specs:
        e = summaries[s.key]
        run = book.store.get_run(ids[s.key])
        configs.append(run.config or {})
        per_run.append(
            {
                "run": s.key,
                "run_id": ids[s.key],
                "status": run.status,
                "wall_s": (
                    round((run.ended_at - run.started_at).total_seconds())
                    if run.started_at and run.ended_at
                    else None
                ),
                "target_steps": s.steps,
                "last_eval_step": e.get("eval/sampled/reward_full", {}).get("step"),
                # each protocol's (reward, penalty) over the full episode, for the seed spread
                **{
                    proto: [e[f"eval/{proto}/{q}_full"]["latest"] for q in ("reward", "penalty")]
                    for proto in PROTOCOLS
                    if f"eval/{proto}/reward_full" in e
                },
                # which phase the constraint is in (constrained runs): share of the batch at λ'_max
                "frac_at_lambda_max": e.get("lagrange/frac_at_max", {}).get("latest"),
            }
        )
    # The paper's columns at the top level (and under policy_mean); extra bounds under
    # "supplementary", each protocol alike.
    extra = {p: {c: v for c, v in t.items() if c not in METHODS} for p, t in result.items()}
    main = {p: {c: v for c, v in t.items() if c in METHODS} for p, t in result.items()}
    out = {**main["sampled"], "policy_mean": main["mean"]}
    if any(extra.values()):
        out["supplementary"] = {**extra["sampled"], "policy_mean": extra["mean"]}
    reached = [r["last_eval_step"] for r in per_run if r["last_eval_step"] is not None]
    out.update(
        {
            "seeds": min((out[m]["seeds"] for m in METHODS if m in out), default=0),
            "steps": min(reached) if reached else 0,
            "target_steps": all_specs[0].steps,
            "finished": all(r["status"] == "succeeded" for r in per_run),
            "runs": per_run,
            # machine time of the table: every run's own wall time, summed (two ran side by side)
            "wall_s": sum(r["wall_s"] or 0 for r in per_run),
            "invocation_wall_s": round(wall_s, 1),
            "command": command,
            "learner_config": learner_config(configs),
            "protocol": "top level: sampled actions (the paper's); policy_mean: the policy mean",
            "cost": "actuator force |gear·u| in N (gear 10), the L2 norm of the force vector",
            "paper": {
                m: {w: {"reward": r, "penalty": p} for w, (r, p) in v.items()}
                for m, v in PAPER.items()
            },
        }
    )
    return out


def reading(res: dict) -> list[str]:
    """What the measured numbers say about the paper's claim, computed from them: how many times
    lower the constrained penalty is than the unconstrained one, whether the bound holds, and
    which phase the constraint ended in."""
    if not all(m in res for m in ("constrained", "unconstrained")):
        return []
    c, u = res["constrained"], res["unconstrained"]
    parts = []
    for window in ("full", "last_half"):
        ratio = u[window]["penalty"] / max(c[window]["penalty"], 1e-9)
        met = "meets" if c[window]["reward"] >= 0.9 else "misses"
        parts.append(
            f"{window.replace('_', ' ')}: penalty {ratio:.1f}× lower than unconstrained, reward "
            f"{c[window]['reward']:.3f} vs {u[window]['reward']:.3f} ({met} r̄ = 0.9)"
        )
    lam = [
        r["frac_at_lambda_max"]
        for r in res["runs"]
        if r["run"].startswith("constrained/") and r.get("frac_at_lambda_max") is not None
    ]
    line = "Reading (sampled actions, constrained vs unconstrained): " + "; ".join(parts) + "."
    if lam:
        line += (
            f" At the end {statistics.fmean(lam):.0%} of the constrained learner's batch still had "
            "λ' at its upper clamp (states where the critic expects the bound to be missed)."
        )
    return [line, ""]


def markdown(res: dict) -> str:
    lines = [
        "# Table I, cartpole swing-up (measured here)",
        "",
        f"Command: `{res['command']}`"
        + (f" (tabulated again by `{res['tabulated_by']}`)" if res.get("tabulated_by") else ""),
        "",
        f"Seeds per method: {res['seeds']}; evaluated at ≥ {res['steps']} env steps of "
        f"{res['target_steps']} planned; all runs finished: {res['finished']}. "
        "Cost: actuator force |gear·u| (N). Each cell: average per-step reward / penalty of the "
        "last evaluation (5 episodes unless the command says otherwise), mean over seeds. "
        f"Machine time: {res['wall_s'] / 3600:.1f} h of runs, two side by side on 2 cores.",
        "",
        "Learner settings of these runs (the cartpole preset at the time): "
        + ", ".join(f"{k} {v}" for k, v in res.get("learner_config", {}).items())
        + ".",
        "",
    ]
    if res.get("supplementary"):
        lines += [
            "Supplementary columns (not in the paper): the constrained agent at other per-step "
            "bounds r̄, to show the phase in which λ(s) leaves its upper clamp and the cost is "
            "traded, which r̄ = 0.9 reaches only late.",
            "",
        ]
    lines += reading(res)
    supplementary = res.get("supplementary", {})
    ours_columns = [*METHODS, *(c for c in supplementary if c != "policy_mean")]
    for proto, label in (("sampled", PROTOCOLS["sampled"]), ("policy_mean", PROTOCOLS["mean"])):
        main, extra = (
            (res, supplementary)
            if proto == "sampled"
            else (res["policy_mean"], supplementary.get("policy_mean", {}))
        )
        table = {**main, **extra}
        lines += [
            f"## {label}",
            "",
            "| window | "
            + " | ".join(f"{m} (ours)" for m in ours_columns)
            + " | "
            + " | ".join(f"{m} (paper)" for m in METHODS)
            + " |",
            "|---" * (len(ours_columns) + len(METHODS) + 1) + "|",
        ]
        for window in ("full", "last_half"):
            ours = [
                f"{table[m][window]['reward']:.3f} / {table[m][window]['penalty']:.3f}"
                if m in table
                else "–"
                for m in ours_columns
            ]
            paper = [f"{PAPER[m][window][0]:.3f} / {PAPER[m][window][1]:.3f}" for m in METHODS]
            lines.append(f"| {window} | " + " | ".join(ours + paper) + " |")
        lines.append("")
    lines += [
        "## Runs",
        "",
        "Full-episode reward / penalty of each run's last evaluation; the last column is the share "
        "of the learner's batch with λ' at its upper bound (1: the bound is not yet met anywhere, "
        "so the cost is not being traded).",
        "",
        "| run | id | status | last evaluation at step | sampled | policy mean | at λ'_max |",
        "|---|---|---|---|---|---|---|",
    ]

    def pair(v: list | None) -> str:
        return f"{v[0]:.3f} / {v[1]:.3f}" if v else "–"

    for r in res["runs"]:
        lam = r.get("frac_at_lambda_max")
        lines.append(
            f"| {r['run']} | {r['run_id']} | {r['status']} | {r['last_eval_step']} | "
            f"{pair(r.get('sampled'))} | {pair(r.get('mean'))} | "
            f"{'–' if lam is None else f'{lam:.2f}'} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300_000)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--parallel", type=int, default=2)
    ap.add_argument("--eval-every", type=int, default=20_000)
    ap.add_argument("--eval-episodes", type=int, default=5)
    ap.add_argument(
        "--data-dir",
        type=Path,
        default=Path("~/.cache/anycost/table1"),
        help="data dir of the server the script starts (its dashboard shows the runs)",
    )
    ap.add_argument(
        "--server",
        help="submit to this running anycost server instead "
        "(e.g. http://127.0.0.1:8000, the app from make run)",
    )
    ap.add_argument(
        "--extra-bounds", type=float, nargs="*", default=[], metavar="R",
        help="supplementary constrained columns at these per-step bounds (e.g. 0.6)",
    )  # fmt: skip
    ap.add_argument(
        "--methods", nargs="+", choices=METHODS, default=list(METHODS),
        help="train only these of the paper's columns (a longer supplementary run, say)",
    )  # fmt: skip
    ap.add_argument(
        "--out", default="table1_cartpole", metavar="NAME",
        help="write results/NAME.json and .md (default: %(default)s, the table the README cites)",
    )  # fmt: skip
    ap.add_argument("--report", action="store_true", help="only write the table from stored runs")
    a = ap.parse_args()
    if a.steps <= 0 or a.seeds <= 0 or a.parallel <= 0:
        print("error: --steps, --seeds and --parallel must be > 0", file=sys.stderr)
        sys.exit(2)
    book = RunBook(a.data_dir, "table1-cartpole", a.server, a.parallel)
    if any(not 0 < b < 1 for b in a.extra_bounds):
        print("error: --extra-bounds: per-step bounds must lie in (0, 1)", file=sys.stderr)
        sys.exit(2)
    if not a.out.replace("_", "").replace("-", "").isalnum():
        print("error: --out: a file name of letters, digits, '_' and '-'", file=sys.stderr)
        sys.exit(2)
    all_specs = specs(
        a.steps, a.seeds, a.eval_every, a.eval_episodes, a.extra_bounds, tuple(a.methods)
    )
    command = "uv run python results/table1_cartpole.py " + shlex.join(sys.argv[1:])
    start = time.time()
    with book.trained(all_specs, report_only=a.report):
        if not book.runs(all_specs):
            print(f"no runs of these columns on {book.url} yet: nothing tabulated", file=sys.stderr)
            return
        res = report(book, all_specs, command, time.time() - start)
    previous = HERE / f"{a.out}.json"
    old = json.loads(previous.read_text()) if a.report and previous.exists() else {}
    if old.get("target_steps") == res["target_steps"]:
        # --report only re-tabulates the stored runs: keep the command that trained them
        res.update(command=old["command"], invocation_wall_s=old.get("invocation_wall_s"))
        res["tabulated_by"] = command
    previous.write_text(json.dumps(res, indent=2) + "\n")
    (HERE / f"{a.out}.md").write_text(markdown(res))
    print(markdown(res))


if __name__ == "__main__":
    main()
