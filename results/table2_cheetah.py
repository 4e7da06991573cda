"""Table II, cheetah-velocity at fixed targets: constrained against clipped-penalty min(r, r̄) − α·c
for an α grid, and the unbounded ∞ row (fixed-penalty on the raw velocity).

    uv run python results/table2_cheetah.py [--targets 0.5 1.5 3] [--alphas 1e-4 1e-3 1e-2]
        [--steps 100000] [--seeds 2] [--parallel 2]
    uv run python results/table2_cheetah.py --report     # tabulate what has run so far

The paper's targets (0.1–0.5 m/s) and α grid were chosen for Minitaur's legs and watts; the
cheetah's gait changes between a shuffle and a gallop over roughly 0.5–3 m/s, and its power at
those speeds is a few hundred W, so α·c crosses the reward's size (≈ target) near α = 1e-3: the
default grid brackets it, 1e-4 undershooting the penalty's weight, 1e-2 overshooting it.

Each (column, target) is one sweep of the jobs API (grid: the seeds) on an `anycost serve` the
script starts on --data-dir (results/runs.py); runs checkpoint (with their replay) and resume
when the script starts again, so the table fills over several sittings. Cells: per-step overshoot
v − target (the first 100 ms left out) / power (W, the same window), the paper's protocol
(sampled actions) and the policy mean, mean over the seeds that have run; in the ∞ row the
velocity itself. The best α of a row (smallest |overshoot|, as the dashboard's Tables view marks
it) is in bold. Writes results/table2_cheetah.json and .md with the command and the steps each
run reached.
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
EXPERIMENT = "table2-cheetah"
UNBOUNDED = "∞"
PROTOCOLS = ("sampled", "mean")
CHEETAH_OPTIONS: list[str] = []
"""On top of the cheetah preset (which took results/cheetah_screen.md's winner: one actor's policy
steps, cost heads learning Q_c / 300); kept so a later screen's choice can be tried here first."""


def column(method: str, alpha: float | None) -> str:
    return method if alpha is None else f"α={alpha:g}"


def specs(targets: list[float], alphas: list[float], steps: int, seeds: int, eval_every: int,
          first_seed: int = 0) -> list[RunSpec]:  # fmt: skip
    """Per seed: constrained and every α at every target, then the ∞ row (one run per α)."""
    out = []
    common = ["--task", "cheetah-velocity", "--steps", str(steps), "--eval-every",
              str(eval_every), "--eval-episodes", "3", "--checkpoint-every", "10000",
              "--experiment", EXPERIMENT, *CHEETAH_OPTIONS]  # fmt: skip
    for seed in range(first_seed, first_seed + seeds):
        for t in targets:
            runs = [("constrained", None), *(("clipped-penalty", a) for a in alphas)]
            for method, alpha in runs:
                args = [*common, "--seed", str(seed), "--method", method, "--target", f"{t:g}"]
                if alpha is not None:
                    args += ["--alpha", f"{alpha:g}"]
                key = f"{column(method, alpha)}@{t:g}/seed{seed}"
                out.append(RunSpec(key, args, steps, {"row": f"{t:g}", "column": column(method, alpha), "seed": seed}))  # fmt: skip
        for a in alphas:
            args = [*common, "--seed", str(seed), "--method", "fixed-penalty", "--alpha", f"{a:g}"]
            key = f"{column('fixed-penalty', a)}@{UNBOUNDED}/seed{seed}"
            out.append(RunSpec(key, args, steps, {"row": UNBOUNDED, "column": column("fixed-penalty", a), "seed": seed}))  # fmt: skip
    return out


def cell_values(book: RunBook, run_id: int, unbounded: bool) -> dict:
    summary = book.store.metric_summary(run_id)
    out = {}
    for p in PROTOCOLS:
        delta = summary.get(f"eval/{p}/{'velocity' if unbounded else 'overshoot'}")
        power = summary.get(f"eval/{p}/penalty_settled")
        out[p] = (delta["latest"] if delta else None, power["latest"] if power else None)
    steps = max((s["step"] for k, s in summary.items() if k.startswith("eval/")), default=None)
    out["steps"] = steps
    return out


def _mean(values: list[float | str | None]) -> float | None:
    """The mean of the finite values; a diverged run's "nan" / "inf" (how the store sends a
    non-finite latest value) counts as missing."""
    got = [v for v in values if isinstance(v, (int, float)) and math.isfinite(v)]
    return statistics.fmean(got) if got else None


def report(book: RunBook, todo: list[RunSpec], command: str, wall_s: float) -> dict:
    ran = book.runs(todo)
    rows: dict[str, dict[str, dict]] = {}
    for spec in todo:
        row, col = spec.meta["row"], spec.meta["column"]
        cell = rows.setdefault(row, {}).setdefault(col, {"runs": []})
        if spec.key in ran:
            run_id = ran[spec.key]
            status = book.store.get_run(run_id).status
            cell["runs"].append({"run": spec.key, "run_id": run_id, "status": status,
                                 **cell_values(book, run_id, row == UNBOUNDED)})  # fmt: skip
    summarise(rows)
    return {"command": command, "wall_s": round(wall_s), "rows": rows}


def summarise(rows: dict[str, dict[str, dict]]) -> None:
    """Each cell's mean over its runs (seeds), and each bounded row's best α (smallest
    |overshoot| with sampled actions, as the dashboard's Tables view marks it)."""
    for row, cols in rows.items():
        for cell in cols.values():
            for p in PROTOCOLS:
                cell[p] = [_mean([r[p][0] for r in cell["runs"]]),
                           _mean([r[p][1] for r in cell["runs"]])]  # fmt: skip
            cell["seeds"] = len(cell["runs"])
            cell["min_steps"] = min((r["steps"] or 0 for r in cell["runs"]), default=0)
        alpha_cols = [c for c in cols if c.startswith("α=") and cols[c]["sampled"][0] is not None]
        best = min(alpha_cols, key=lambda c: abs(cols[c]["sampled"][0]), default=None)
        if row != UNBOUNDED and best is not None:
            cols[best]["best"] = True


TITLE = "# Table II, cheetah-velocity at fixed targets (measured here)"
ABOUT = ("Cells: overshoot v − target (m/s) / power (W), first 100 ms left out; the ∞ row: "
         "velocity (m/s) / power. Best α per row (smallest |overshoot|) in bold.")  # fmt: skip


def markdown(res: dict, steps: int, title: str = TITLE, about: str = ABOUT) -> str:
    cols = sorted(
        {c for r in res["rows"].values() for c in r}, key=lambda c: (c != "constrained", c)
    )
    lines = [title, "", f"Command: `{res['command']}`", "",
             f"Runs of {steps} env steps planned; each cell says the steps its runs reached and "
             f"their seeds. {about}", ""]  # fmt: skip
    for p in PROTOCOLS:
        lines += [f"## {'sampled actions (the paper protocol)' if p == 'sampled' else 'policy mean'}", "",
                  "| target | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]  # fmt: skip
        for row in sorted(res["rows"], key=lambda r: float("inf") if r == UNBOUNDED else float(r)):
            cells = []
            for c in cols:
                cell = res["rows"][row].get(c)
                if not cell or cell[p][0] is None:
                    cells.append("–")
                    continue
                power = "–" if cell[p][1] is None else f"{cell[p][1]:.0f}"
                text = f"{cell[p][0]:+.2f} / {power}"
                text = f"**{text}**" if cell.get("best") and p == "sampled" else text
                cells.append(f"{text} ({cell['seeds']}×, {cell['min_steps'] // 1000}k)")
            lines.append(f"| {row} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--targets", type=float, nargs="+", default=[0.5, 1.5, 3.0])
    ap.add_argument("--alphas", type=float, nargs="+", default=[1e-4, 1e-3, 1e-2])
    add_book_options(
        ap, data_dir="~/.cache/anycost/table2", steps=100_000, seeds=2, eval_every=20_000
    )
    a = ap.parse_args()
    check_book_options(a)
    if any(t <= 0 for t in a.targets) or any(x <= 0 for x in a.alphas):
        print("error: --targets and --alphas must be > 0", file=sys.stderr)
        sys.exit(2)
    book = RunBook(a.data_dir, EXPERIMENT, a.server, a.parallel)
    todo = specs(a.targets, a.alphas, a.steps, a.seeds, a.eval_every, a.first_seed)
    command = "uv run python results/table2_cheetah.py " + shlex.join(sys.argv[1:])
    start = time.time()
    with book.trained(todo, report_only=a.report):
        res = report(book, todo, command, time.time() - start)
        (HERE / "table2_cheetah.json").write_text(json.dumps(res, indent=1) + "\n")
        write_markdown(HERE / "table2_cheetah.md", markdown(res, a.steps))
        print(markdown(res, a.steps))


if __name__ == "__main__":
    main()
