"""results/table1_cartpole.py's options, without training: which runs it plans and its errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from support.patience import patient

RESULTS = Path(__file__).resolve().parents[2] / "results"
sys.path.insert(0, str(RESULTS))

import table1_cartpole  # noqa: E402


def test_methods_plans_only_those_columns_with_the_paper_bound():
    specs = table1_cartpole.specs(5000, 2, 1000, 1, methods=("constrained", "unconstrained"))
    assert [s.key for s in specs] == [
        "constrained/seed0", "unconstrained/seed0", "constrained/seed1", "unconstrained/seed1",
    ]  # fmt: skip
    bound = {s.key: s.args[s.args.index("--bound") + 1] for s in specs if "--bound" in s.args}
    assert bound == {"constrained/seed0": "0.9", "constrained/seed1": "0.9"}
    assert len(table1_cartpole.specs(5000, 1, 1000, 1)) == 3  # all three by default


def test_bad_out_name_and_method_are_one_line_errors(tmp_path):
    script = str(RESULTS / "table1_cartpole.py")
    for args, needle in (
        (["--out", "../escape"], "--out"),
        (["--methods", "sac"], "--methods"),
    ):
        proc = subprocess.run(
            [sys.executable, script, *args, "--data-dir", str(tmp_path), "--report"],
            capture_output=True, text=True, timeout=patient(60),
        )  # fmt: skip
        assert proc.returncode == 2
        assert needle in proc.stderr and "Traceback" not in proc.stderr


def test_the_paper_column_is_table_one_from_the_shared_file():
    # results/paper.json is the dashboard's copy too; these are Table I's cartpole rows
    assert table1_cartpole.PAPER == {
        "constrained": {"full": (0.891, 0.302), "last_half": (0.998, 0.013)},
        "unconstrained": {"full": (0.885, 1.918), "last_half": (1.000, 1.459)},
        "original": {"full": (0.895, 0.733), "last_half": (0.998, 0.074)},
    }
