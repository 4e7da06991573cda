"""results/table1_cartpole.py and table2_cheetah.py without training: which runs they plan, their
errors, and how Table II's cells are made from runs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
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


def test_table2_plans_every_cell_and_the_unbounded_row():
    import table2_cheetah
    from runs import spec_job

    specs = table2_cheetah.specs([0.5, 3.0], [1e-3, 1e-2], 5000, 1, 1000)
    assert [s.key for s in specs] == [
        "constrained@0.5/seed0", "α=0.001@0.5/seed0", "α=0.01@0.5/seed0",
        "constrained@3/seed0", "α=0.001@3/seed0", "α=0.01@3/seed0",
        "α=0.001@∞/seed0", "α=0.01@∞/seed0",
    ]  # fmt: skip
    jobs = {s.key: spec_job(s)[0] for s in specs}
    assert jobs["constrained@3/seed0"]["target"] == 3.0
    assert (jobs["α=0.01@0.5/seed0"]["method"], jobs["α=0.01@0.5/seed0"]["alpha"]) == (
        "clipped-penalty", 0.01,
    )  # fmt: skip
    assert jobs["α=0.001@∞/seed0"]["method"] == "fixed-penalty"
    assert "target" not in jobs["α=0.001@∞/seed0"]  # the unbounded row: raw velocity
    from trainer.cli import parse_config

    cfg, _ = parse_config(specs[0].args)  # the preset's scaled cost heads, as screened
    assert cfg.cost_scale == 300.0 and cfg.epsilon_mean == 1e-2


def test_table2_bad_targets_are_one_line_errors(tmp_path):
    script = str(RESULTS / "table2_cheetah.py")
    proc = subprocess.run(
        [sys.executable, script, "--targets", "0", "--data-dir", str(tmp_path), "--report"],
        capture_output=True, text=True, timeout=patient(60),
    )  # fmt: skip
    assert proc.returncode == 2 and "--targets" in proc.stderr and "Traceback" not in proc.stderr


def test_table2_cells_average_seeds_and_mark_the_alpha_closest_to_its_target():
    from types import SimpleNamespace

    import table2_cheetah

    specs = table2_cheetah.specs([1.0], [1e-3, 1e-2], 5000, 2, 1000)
    overshoot = {"constrained": 0.05, "α=0.001": 0.3, "α=0.01": -0.1}  # per column, seed 0
    ids = {s.key: i for i, s in enumerate(specs)}

    def summary(run_id: int) -> dict:
        spec = specs[run_id]
        seed, col = spec.meta["seed"], spec.meta["column"]
        v = overshoot.get(col, 2.0) + 0.1 * seed  # seed 1 a little faster
        return {f"eval/{p}/{k}": {"latest": x, "step": 5000} for p in ("sampled", "mean")
                for k, x in (("overshoot", v), ("velocity", v), ("penalty_settled", 100.0 + seed))}  # fmt: skip

    store = SimpleNamespace(metric_summary=summary,
                            get_run=lambda i: SimpleNamespace(status="succeeded"))  # fmt: skip
    book = SimpleNamespace(runs=lambda todo: ids, store=store)
    res = table2_cheetah.report(book, specs, "cmd", 1.0)
    row = res["rows"]["1"]
    assert row["constrained"]["sampled"] == [pytest.approx(0.10), pytest.approx(100.5)]
    assert row["constrained"]["seeds"] == 2
    assert row["α=0.01"].get("best") and not row["α=0.001"].get("best")  # |−0.05| < |0.35|
    assert "best" not in res["rows"]["∞"]["α=0.001"]  # velocities: nothing to be closest to
    assert "**-0.05 / 100** (2×, 5k)" in table2_cheetah.markdown(res, 5000)


def test_table3_trains_one_conditional_policy_per_column_scored_at_every_row():
    from types import SimpleNamespace

    import table3_cheetah
    from runs import spec_job

    specs = table3_cheetah.specs(0.5, 3.0, 6, 3.5, [1e-3], 5000, 1, 1000)
    assert [s.key for s in specs] == ["constrained/seed0", "α=0.001/seed0"]
    job = spec_job(specs[1])[0]
    assert spec_job(specs[0])[0]["record_rollouts"] is True  # the demo run's rollouts and heatmaps
    assert "record_rollouts" not in job
    assert [s.key for s in table3_cheetah.specs(0.5, 3.0, 6, 3.5, [], 5000, 1, 1000)] == [
        "constrained/seed0"
    ]
    assert tuple(job["target_range"]) == (0.5, 3.0)
    assert tuple(job["eval_extra_targets"]) == (3.5,) and job["eval_grid"] == 6
    assert (job["method"], job["alpha"]) == ("clipped-penalty", 0.001)
    targets = table3_cheetah.row_targets(0.5, 3.0, 6, 3.5)
    assert targets == [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5]

    def summary(run_id: int) -> dict:  # run 0 overshoots by 0.1, run 1 by 0.3 + z / 10
        return {f"eval/{p}/z={z:g}/{k}": {"latest": v, "step": 5000}
                for z in targets for p in ("sampled", "mean")
                for k, v in (("overshoot", 0.1 if run_id == 0 else 0.3 + z / 10),
                             ("penalty_settled", 50.0 * (run_id + 1)))}  # fmt: skip

    store = SimpleNamespace(metric_summary=summary,
                            get_run=lambda i: SimpleNamespace(status="succeeded"))  # fmt: skip
    book = SimpleNamespace(runs=lambda todo: {s.key: i for i, s in enumerate(specs)}, store=store)
    res = table3_cheetah.report(book, specs, targets, "cmd", 1.0)
    assert set(res["rows"]) == {"0.5", "1", "1.5", "2", "2.5", "3", "3.5"}
    assert res["rows"]["3.5"]["α=0.001"]["sampled"] == [pytest.approx(0.65), 100.0]
    assert res["rows"]["1"]["constrained"]["mean"] == [pytest.approx(0.1), 50.0]
    text = table3_cheetah.markdown(res, 5000, table3_cheetah.TITLE, table3_cheetah.ABOUT)
    assert "| 3.5 | +0.10 / 50 (1×, 5k) | **+0.65 / 100** (1×, 5k) |" in text


def test_table2_leaves_a_diverged_seed_out_of_the_mean():
    import table2_cheetah

    assert table2_cheetah._mean([0.2, "nan", None, 0.4, "inf"]) == pytest.approx(0.3)
    assert table2_cheetah._mean(["nan"]) is None


def test_fig4_pairs_the_global_and_per_state_lambda_and_draws_the_three_panels(tmp_path):
    import fig4_cheetah
    from runs import spec_job

    specs = fig4_cheetah.specs(1.0, 5000, 1, 1000)
    assert [spec_job(s)[0]["method"] for s in specs] == ["constrained-global", "constrained"]
    assert all(spec_job(s)[0]["target"] == 1.0 for s in specs)
    steps = [1000, 2000, 3000, 4000]
    swinging = {"eval/sampled/overshoot": {"step": steps, "value": [-0.5, 0.4, -0.3, 0.3]},
                "eval/sampled/velocity": {"step": steps, "value": [0.5, 1.4, 0.7, 1.3]},
                "eval/sampled/penalty_settled": {"step": steps, "value": [100.0, 300, 150, 280]},
                "lagrange/lambda_mean": {"step": steps, "value": [10.0, 50, 5, 40]},
                "lagrange/lambda_std": {"step": steps, "value": [0.0] * 4}}  # fmt: skip
    r = fig4_cheetah.reading(swinging)  # the second half: steps 3000 and 4000
    assert r["mean_abs_overshoot"] == pytest.approx(0.3)
    assert r["overshoot_std"] == pytest.approx(0.3)
    assert (r["mean_power"], r["mean_lambda"]) == (pytest.approx(215.0), pytest.approx(22.5))
    res = {"command": "cmd", "wall_s": 1, "target": 1.0, "runs": [
        {"run": s.key, "method": s.meta["method"], "seed": 0, "steps": 4000, "curves": swinging,
         "reading": r} for s in specs]}  # fmt: skip
    png = tmp_path / "fig4.png"
    fig4_cheetah.draw(res, png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert "| constrained-global seed 0 | 4000 | 0.30 | 0.30 | 215 | 22.5 |" in (
        fig4_cheetah.markdown(res)
    )


def test_a_rerun_rewrites_the_table_and_keeps_the_reading_a_person_wrote(tmp_path):
    from runs import write_markdown

    md = tmp_path / "table.md"
    write_markdown(md, "# T\n\n| a |\n| 1 |\n")
    md.write_text(md.read_text() + "\n## Reading\n\nconstrained wins at 1 m/s.\n")
    write_markdown(md, "# T\n\n| a |\n| 2 |\n")
    assert md.read_text() == "# T\n\n| a |\n| 2 |\n\n## Reading\n\nconstrained wins at 1 m/s.\n"
