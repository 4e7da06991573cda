"""Table III, cheetah-velocity, conditional: one policy per method trained on targets z ~ U[lo, hi]
and evaluated at a grid of targets inside the range and one outside it.

    uv run python results/table3_cheetah.py [--range 0.5 3] [--grid 6] [--outside 3.5]
        [--alphas 1e-4 1e-3 1e-2] [--steps 200000] [--seeds 2] [--parallel 2]
    uv run python results/table3_cheetah.py --report

The paper trained Minitaur on z ∈ [0, 0.5] m/s and evaluated 0, 0.1, …, 0.5 and 0.6; the cheetah's
range is 0.5–3 m/s for the reasons results/table2_cheetah.py gives. Columns: constrained and
clipped-penalty min(r, z) − α·c for the α grid (no ∞ row: an unbounded reward has no target to
condition on). Each trained run is evaluated at every row's target (`eval/…/z=…/…`, the trainer's
`--eval-grid` plus `--eval-extra-targets` for the target outside the range). Cells and the bold
best α as in Table II (results/table2_cheetah.py, whose report code this shares). Runs are sweeps
on the server the script starts (results/runs.py), checkpointed and resumed across sittings.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

import numpy as np
from runs import RunBook, RunSpec, add_book_options, check_book_options, write_markdown
from table2_cheetah import CHEETAH_OPTIONS, PROTOCOLS, column, markdown, summarise

HERE = Path(__file__).resolve().parent
EXPERIMENT = "table3-cheetah"
TITLE = "# Table III, cheetah-velocity, one conditional policy per column (measured here)"
ABOUT = ("Rows: the target the policy was given; the last row lies outside the training range. "
         "Cells: overshoot v − target (m/s) / power (W), first 100 ms left out. Best α per row "
         "(smallest |overshoot|) in bold.")  # fmt: skip


def row_targets(lo: float, hi: float, grid: int, outside: float) -> list[float]:
    """The targets every run is evaluated at: the trainer's grid over [lo, hi], then `outside`."""
    return [float(z) for z in np.linspace(lo, hi, grid)] + [outside]


def specs(lo: float, hi: float, grid: int, outside: float, alphas: list[float], steps: int,
          seeds: int, eval_every: int, first_seed: int = 0) -> list[RunSpec]:  # fmt: skip
    out = []
    for seed in range(first_seed, first_seed + seeds):
        for method, alpha in [("constrained", None), *(("clipped-penalty", a) for a in alphas)]:
            args = ["--task", "cheetah-velocity", "--method", method, "--target-range", f"{lo:g}",
                    f"{hi:g}", "--eval-grid", str(grid), "--eval-extra-targets", f"{outside:g}",
                    "--steps", str(steps), "--seed", str(seed), "--eval-every", str(eval_every),
                    "--eval-episodes", "2", "--checkpoint-every", "10000",
                    "--experiment", EXPERIMENT, *CHEETAH_OPTIONS]  # fmt: skip
            if alpha is not None:
                args += ["--alpha", f"{alpha:g}"]
            else:  # the constrained policy is the dashboard's demo run (results/demo.py)
                args += ["--record-rollouts"]
            col = column(method, alpha)
            out.append(RunSpec(f"{col}/seed{seed}", args, steps, {"column": col, "seed": seed}))
    return out


def report(book: RunBook, todo: list[RunSpec], targets: list[float], command: str,
           wall_s: float) -> dict:  # fmt: skip
    ran = book.runs(todo)
    rows: dict[str, dict[str, dict]] = {f"{z:g}": {} for z in targets}
    for spec in todo:
        if spec.key not in ran:
            continue
        run_id = ran[spec.key]
        summary = book.store.metric_summary(run_id)
        status = book.store.get_run(run_id).status
        for z in targets:
            cell = rows[f"{z:g}"].setdefault(spec.meta["column"], {"runs": []})
            values = {}
            for p in PROTOCOLS:
                over = summary.get(f"eval/{p}/z={z:g}/overshoot")
                power = summary.get(f"eval/{p}/z={z:g}/penalty_settled")
                values[p] = (over["latest"] if over else None, power["latest"] if power else None)
            steps = (summary.get(f"eval/sampled/z={z:g}/overshoot") or {}).get("step")
            cell["runs"].append({"run": spec.key, "run_id": run_id, "status": status,
                                 "steps": steps, **values})  # fmt: skip
    summarise(rows)
    return {"command": command, "wall_s": round(wall_s), "targets": targets, "rows": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--range", type=float, nargs=2, default=[0.5, 3.0], metavar=("LO", "HI"))
    ap.add_argument("--grid", type=int, default=6, help="targets evaluated across the range")
    ap.add_argument("--outside", type=float, default=3.5, help="a target outside the range")
    ap.add_argument("--alphas", type=float, nargs="*", default=[1e-4, 1e-3, 1e-2],
                    help="clipped-penalty columns (none: the constrained column alone)")  # fmt: skip
    add_book_options(
        ap, data_dir="~/.cache/anycost/table3", steps=200_000, seeds=2, eval_every=50_000
    )
    a = ap.parse_args()
    lo, hi = a.range
    if not 0 <= lo < hi or lo <= a.outside <= hi or a.grid < 2:
        print("error: --range needs 0 <= LO < HI, --outside a target outside it, --grid >= 2",
              file=sys.stderr)  # fmt: skip
        sys.exit(2)
    check_book_options(a)
    if any(x <= 0 for x in a.alphas):
        print("error: --alphas must be > 0", file=sys.stderr)
        sys.exit(2)
    book = RunBook(a.data_dir, EXPERIMENT, a.server, a.parallel)
    todo = specs(lo, hi, a.grid, a.outside, a.alphas, a.steps, a.seeds, a.eval_every,
                 a.first_seed)  # fmt: skip
    command = "uv run python results/table3_cheetah.py " + shlex.join(sys.argv[1:])
    start = time.time()
    with book.trained(todo, report_only=a.report):
        targets = row_targets(lo, hi, a.grid, a.outside)
        res = report(book, todo, targets, command, time.time() - start)
        text = markdown(res, a.steps, TITLE, ABOUT)
        (HERE / "table3_cheetah.json").write_text(json.dumps(res, indent=1) + "\n")
        write_markdown(HERE / "table3_cheetah.md", text)
        print(text)


if __name__ == "__main__":
    main()
