"""Screening for issue 14's sample-efficiency target: which trainer settings bring our agent's
suite return on cartpole swing-up to 800 in fewer env steps (SB3 SAC: 811 at 50k here).

    uv run python results/sample_efficiency_screen.py --variants baseline critic_lr_3e-4 [--steps 50000]
    uv run python results/sample_efficiency_screen.py --report   # tabulate what has run so far

Each variant is one run of bench/sample_efficiency.py with ``--no-sac`` (the benchmark's own
protocol: ``--method original``, the suite's reward, evaluated every 10k steps with the policy
mean over 5 episodes from fixed initial states) and ``--set`` options on top of the preset. One
seed to screen; a variant that wins is then run beside SAC by the benchmark itself. Two runs at
a time; a finished run's result (the benchmark's last line) is kept in
results/sample_efficiency_screen/<variant>_seed<S>.json, so a second start runs only what is
missing (a run cut off midway starts again from step 0: the benchmark does not checkpoint).
Writes results/sample_efficiency_screen.md with the command and each run's wall time.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
OUT = HERE / "sample_efficiency_screen"

VARIANTS: dict[str, tuple[str, list[str]]] = {
    "baseline": ("the preset before this screening: critic_lr 1e-4 (Table IV; seed 0 ran with no "
                 "--set, when 1e-4 was the preset)", ["critic_lr=1e-4"]),
    "critic_lr_3e-4": ("critic learning rate 3e-4 (SAC's) instead of Table IV's 1e-4",
                       ["critic_lr=3e-4"]),
    "batch_64": ("64 sequences of 4 per update (256 transitions, SAC's batch) instead of 32",
                 ["batch_size=64"]),
    "critic_lr_1e-3": ("critic learning rate 1e-3 (the cartpole preset since this screening)",
                       ["critic_lr=1e-3"]),
}  # fmt: skip
"""name → (what it tests, ``--set`` FIELD=VALUE pairs on top of the preset)"""

READINGS: list[str] = [
    "The critic's learning rate is what held the agent back. At Table IV's 1e-4 seed 0 was at 459 "
    "at 50k steps; at 3e-4 it was at 713, at 1e-3 at 832 (800 first reached at 30k). A batch of "
    "64 sequences at 1e-4 reached 594, for 1.36x the CPU time (1259 s against 925 s over 50k steps).",
    "On two more seeds at 1e-3 the agent was at 768 and 653 at 50k (best 768 and 675), so 800 by "
    "50k steps is one seed in three: faster than the old preset on every seed, not yet as fast "
    "as SAC on every seed (SAC's 811 at 50k is itself one seed). 1e-3 is the cartpole preset "
    "since (CPU_DEPARTURES in trainer/config.py).",
]
"""What the measurements say, written after reading the table (each figure from it)."""


def result_path(name: str, seed: int) -> Path:
    return OUT / f"{name}_seed{seed}.json"


def run_variant(name: str, seed: int, steps: int) -> None:
    path = result_path(name, seed)
    if path.exists():
        return
    cmd = [sys.executable, str(ROOT / "bench" / "sample_efficiency.py"), "--steps", str(steps),
           "--seed", str(seed), "--no-sac"]  # fmt: skip
    for item in VARIANTS[name][1]:
        cmd += ["--set", item]
    start = time.time()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        print(f"{name} seed {seed}: exit {proc.returncode}\n{proc.stderr[-2000:]}", flush=True)
        return
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    result["variant"] = name
    result["command"] = shlex.join(["uv", "run", "python", *cmd[1:]]).replace(str(ROOT) + "/", "")
    result["wall_s_total"] = round(time.time() - start)
    OUT.mkdir(exist_ok=True)
    path.write_text(json.dumps(result, indent=1) + "\n")
    print(f"{name} seed {seed}: done in {result['wall_s_total']} s", flush=True)


def write_report() -> None:
    rows = []
    for path in sorted(OUT.glob("*.json")):
        r = json.loads(path.read_text())
        if r.get("variant") in VARIANTS:
            rows.append(r)
    steps = sorted({p["step"] for r in rows for p in r["curves"]["ours"]})
    names = [n for n in VARIANTS if any(r["variant"] == n for r in rows)]
    command = (
        f"uv run python results/sample_efficiency_screen.py --variants {' '.join(names)} "
        f"--steps {max(r['steps'] for r in rows) if rows else 50_000}"
    )
    lines = [
        "# Sample-efficiency screening on cartpole swing-up (issue 14)",
        "",
        f"Command: `{command}` (each row is one `bench/sample_efficiency.py --no-sac --steps N "
        "--seed S --set …`, its command in its JSON file under results/sample_efficiency_screen/;"
        " one seed per variant, so a difference of one run is a hint, not a result).",
        "",
        "Suite return (policy mean, mean of 5 episodes) at each evaluation; SB3 SAC on this "
        "machine: 811 at 50k steps (`bench/sample_efficiency.py --steps 100000`, stop 20). "
        "Training wall times are not a speed measure: two runs shared the 2 cores, with test "
        "runs beside them at times.",
        "",
        "| variant | seed | "
        + " | ".join(f"{s // 1000}k" for s in steps)
        + " | steps to 800 | training wall s | what it tests |",
        "|---" * (len(steps) + 5) + "|",
    ]
    for r in sorted(rows, key=lambda r: (list(VARIANTS).index(r["variant"]), r["seed"])):
        by_step = {p["step"]: p for p in r["curves"]["ours"]}
        cells = [f"{by_step[s]['return']:.0f}" if s in by_step else "–" for s in steps]
        last = r["curves"]["ours"][-1]
        lines.append(
            f"| {r['variant']} | {r['seed']} | "
            + " | ".join(cells)
            + f" | {r['ours_steps_to_800'] or '–'} | {last['wall_s']:.0f} "
            f"| {VARIANTS[r['variant']][0]} |"
        )
    lines += ["", "## Readings", "", *(f"- {r}" for r in READINGS)]
    (HERE / "sample_efficiency_screen.md").write_text("\n".join(lines) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    ap.add_argument("--steps", type=int, default=50_000)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--parallel", type=int, default=2)
    ap.add_argument("--report", action="store_true", help="only write the table from results")
    a = ap.parse_args()
    if a.steps <= 0 or a.steps % 10_000 or a.seeds <= 0 or a.parallel <= 0:
        print("error: --steps must be a positive multiple of 10000; --seeds and --parallel > 0",
              file=sys.stderr)  # fmt: skip
        sys.exit(2)
    if not a.report:
        todo = [(name, seed) for seed in range(a.seeds) for name in a.variants]
        with ThreadPoolExecutor(a.parallel) as pool:
            list(pool.map(lambda t: run_variant(t[0], t[1], a.steps), todo))
    write_report()


if __name__ == "__main__":
    main()
