"""results/runs.py: a table's runs go through the jobs API as sweeps on a real `anycost serve`,
are visible there while they train, are picked up (not submitted again) by a second start, and
the report reads them back through the same API."""

from __future__ import annotations

import sys

import httpx
import pytest
from support.paths import REPO
from support.patience import patient

sys.path.insert(0, str(REPO / "results"))

import table1_cartpole
from runs import RunBook

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]  # a server and a trainer job


def test_a_table_trains_as_one_sweep_per_column_and_reports_through_the_api(tmp_path):
    # 400 steps: fewer than learning_starts, so the job is an env loop and one evaluation
    specs = table1_cartpole.specs(400, 1, 400, 1, methods=("original",))
    book = RunBook(tmp_path / "data", "table1-cartpole", parallel=1).open()
    book.poll_s = 0.5
    try:
        book.run_all(specs)
        sweeps = httpx.get(f"{book.url}/api/sweeps").json()["data"]
        assert [s["name"] for s in sweeps] == ["table1-cartpole/original (400 steps)"]
        (sweep,) = sweeps
        assert sweep["grid"] == {"seed": [0]} and sweep["base_config"]["method"] == "original"
        assert [j["state"] for j in sweep["jobs"]] == ["succeeded"]
        run_id = sweep["jobs"][0]["run_id"]
        assert book.runs() == {"original/seed0": run_id}
        run = httpx.get(f"{book.url}/api/runs/{run_id}").json()
        assert run["status"] == "succeeded" and run["config"]["steps"] == 400

        book.run_all(specs)  # a second start carries on with the sweep it finds
        assert len(httpx.get(f"{book.url}/api/sweeps").json()["data"]) == 1

        # a second seed asked for later: one more sweep, of that seed only
        book.run_all(table1_cartpole.specs(400, 2, 400, 1, methods=("original",)))
        later, first = httpx.get(f"{book.url}/api/sweeps").json()["data"]
        assert first["id"] == sweep["id"] and first["grid"] == {"seed": [0]}
        assert later["name"] == "table1-cartpole/original (400 steps; seeds 1)"
        assert later["grid"] == {"seed": [1]} and later["states"] == {"succeeded": 1}
        assert book.runs() == {"original/seed0": run_id, "original/seed1": later["jobs"][0]["run_id"]}  # fmt: skip

        res = table1_cartpole.report(book, specs, "cmd", 0.0)
        (row,) = res["runs"]
        assert (row["run_id"], row["status"], row["last_eval_step"]) == (run_id, "succeeded", 400)
        summary = httpx.get(f"{book.url}/api/runs/{run_id}/metrics/summary").json()
        assert row["mean"][0] == pytest.approx(summary["eval/mean/reward_full"]["latest"])
    finally:
        book.close()
    assert book.proc is not None and book.proc.returncode is not None  # its server stopped


def test_a_report_without_runs_leaves_the_committed_table_alone(tmp_path):
    import subprocess

    before = (REPO / "results" / "table1_cartpole.json").read_bytes()
    proc = subprocess.run(
        [sys.executable, str(REPO / "results" / "table1_cartpole.py"), "--report",
         "--data-dir", str(tmp_path / "empty")],
        capture_output=True, text=True, timeout=patient(180),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "nothing tabulated" in proc.stderr
    assert (REPO / "results" / "table1_cartpole.json").read_bytes() == before
