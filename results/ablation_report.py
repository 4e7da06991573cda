"""Tabulates the cartpole ablation runs (results/ablations_cartpole.py) from the run store.

For each run: its evaluation curve (policy mean and sampled), the last evaluation, the best one
(the collapse after learning shows as a peak above the last), the diagnostics the trainer logged
at the last evaluation (``diag/…``), the learner's λ' and KL readings, and the run's wall time.
"""

from __future__ import annotations

import json
from pathlib import Path

from runs import RunBook

CURVE_KEYS = (
    "eval/mean/reward_full", "eval/mean/reward_last_half", "eval/sampled/reward_full",
    "eval/sampled/penalty_full", "eval/sampled/penalty_last_half", "eval/mean/penalty_last_half",
)  # fmt: skip
DIAG_KEYS = (
    "diag/q_r_bias", "diag/q_r_bias_balance", "diag/q_r_bias_swingup", "diag/q_c_bias",
    "diag/q_c_bias_balance", "diag/lambda_at_max", "diag/lambda_at_max_meeting",
    "diag/lambda_at_max_balance", "diag/meeting_frac", "diag/std_balance", "diag/std_meeting",
    "diag/penalty_gap_full", "diag/penalty_gap_last_half",
)  # fmt: skip
LEARNER_KEYS = ("lagrange/frac_at_max", "lagrange/raw_max", "mpo/kl_mean", "mpo/std_mean")


def run_result(book: RunBook, key: str, run_id: int) -> dict:
    store = book.store
    run = store.get_run(run_id)
    series = store.read_series(run_id, list(CURVE_KEYS), max_points=None)[run_id]
    summary = store.metric_summary(run_id)
    curve = {}
    for k in CURVE_KEYS:
        if k in series:
            for step, value in zip(series[k]["step"], series[k]["value"], strict=True):
                curve.setdefault(int(step), {})[k.removeprefix("eval/")] = value
    steps = sorted(curve)
    best = max(steps, key=lambda s: curve[s].get("mean/reward_full", -1.0), default=None)
    wall = None
    if run.started_at and run.ended_at:
        wall = round((run.ended_at - run.started_at).total_seconds())
    return {
        "run": key,
        "run_id": run_id,
        "status": run.status,
        "config": {k: v for k, v in (run.config or {}).items() if k in CONFIG_SHOWN},
        "wall_s": wall,
        "last_eval_step": steps[-1] if steps else None,
        "last": curve[steps[-1]] if steps else {},
        "best_step": best,
        "best": curve[best] if best is not None else {},
        "curve": [{"step": s, **curve[s]} for s in steps],
        "diagnostics": {k: summary[k]["latest"] for k in DIAG_KEYS if k in summary},
        "learner": {k: summary[k]["latest"] for k in LEARNER_KEYS if k in summary},
        "kl_mean_max": summary.get("mpo/kl_mean", {}).get("max"),
    }


CONFIG_SHOWN = (
    "epsilon_mean", "epsilon_cov", "retrace", "seq_len", "replay_size", "cost_loss_weight",
    "cost_scale", "lambda_antiwindup", "bound_slack", "bound_slack_after",
    "target_update_period", "steps", "seed",
)  # fmt: skip


def _f(v, digits: int = 3) -> str:
    return "–" if v is None else f"{v:.{digits}f}"


def markdown(res: dict, variants: dict) -> str:
    lines = [
        "# Ablations, cartpole swing-up, constrained at r̄ = 0.9 (measured here)",
        "",
        "Commands (each trained some of the runs; `--report` tabulates them again):",
        "",
        *[f"    {c}" for c in res["commands"]],
        "",
        "Each run: the cartpole preset plus the variant's options, one seed unless the table "
        "lists more; evaluations every 10k env steps, 5 episodes per protocol. R = average "
        "per-step task reward, P = average per-step penalty |10·u| (N). 'best' is the evaluation "
        "with the highest policy-mean full-episode reward (a best far above the last is the "
        "collapse after learning). Diagnostics are from the last evaluation: Q_r bias = Q_r(s,a) − "
        "discounted Monte-Carlo return of the sampled rollout (balance: cos θ > 0.95); λ'@max "
        "(meeting) = share of the states whose own return meets V̄_r = 90 with λ' at its upper "
        "clamp; σ (balance) = policy std in upright states; gap = sampled − mean penalty.",
        "",
        "| variant | seed | steps | wall | mean R full / last half | sampled P full / last half "
        "| best mean R (step) | Q_r bias all / balance | λ'@max batch / meeting | σ balance "
        "| P gap full | max KL_μ |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in res["runs"]:
        last, d, lr = r["last"], r["diagnostics"], r["learner"]
        wall = "–" if r["wall_s"] is None else f"{r['wall_s'] / 60:.0f} min"
        best = (
            f"{_f(r['best'].get('mean/reward_full'))} ({r['best_step'] // 1000}k)"
            if r["best_step"]
            else "–"
        )
        variant, _, seed = r["run"].partition("/")
        lines.append(
            f"| {variant} | {seed.removeprefix('seed')} | {r['last_eval_step'] or 0} | {wall} | "
            f"{_f(last.get('mean/reward_full'))} / {_f(last.get('mean/reward_last_half'))} | "
            f"{_f(last.get('sampled/penalty_full'), 2)} / "
            f"{_f(last.get('sampled/penalty_last_half'), 2)} | {best} | "
            f"{_f(d.get('diag/q_r_bias'), 1)} / {_f(d.get('diag/q_r_bias_balance'), 1)} | "
            f"{_f(lr.get('lagrange/frac_at_max'), 2)} / "
            f"{_f(d.get('diag/lambda_at_max_meeting'), 2)} | "
            f"{_f(d.get('diag/std_balance'), 3)} | {_f(d.get('diag/penalty_gap_full'), 2)} | "
            f"{_f(r['kl_mean_max'], 3)} |"
        )
    lines += ["", "## Variants", ""]
    for name, (what, args) in variants.items():
        if any(r["run"].startswith(f"{name}/") for r in res["runs"]):
            lines.append(f"- `{name}`: {what} (`{' '.join(args) or 'preset'}`)")
    lines += [
        "",
        "## Curves (policy-mean full-episode reward / sampled penalty, per 10k steps)",
        "",
    ]
    for r in res["runs"]:
        pts = " ".join(
            f"{c['step'] // 1000}k:{_f(c.get('mean/reward_full'), 2)}/"
            f"{_f(c.get('sampled/penalty_full'), 1)}"
            for c in r["curve"]
        )
        lines.append(f"- {r['run']}: {pts}")
    if res.get("readings"):
        lines += ["", "## Readings", "", *(f"- {r}" for r in res["readings"])]
    return "\n".join(lines) + "\n"


def write_report(book: RunBook, here: Path, command: str, wall_s: float, variants: dict,
                 readings: list[str]) -> dict:  # fmt: skip
    runs = [run_result(book, key, rid) for key, rid in book.runs().items()]
    old_path = here / "ablations_cartpole.json"
    old = json.loads(old_path.read_text()) if old_path.exists() else {}
    commands = old.get("commands", [])
    if "--report" not in command.split() and command not in commands:
        commands.append(command)  # each screening invocation trained some of the runs
    # A run measured on an earlier machine whose run store is gone stays in the table as it was
    # measured; one of the same key in this store replaces it.
    here_now = {r["run"] for r in runs}
    runs = [r for r in old.get("runs", []) if r["run"] not in here_now] + runs
    res = {
        "commands": commands,
        "invocation_wall_s": round(wall_s, 1),
        "runs": runs,
        "readings": readings,
    }
    old_path.write_text(json.dumps(res, indent=1) + "\n")
    md = markdown(res, variants)
    (here / "ablations_cartpole.md").write_text(md)
    print(md)
    return res
