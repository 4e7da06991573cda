"""Smoke tests with real physics and a real Tracker on SQLite: every task and every method trains
and logs its keys, a run resumes where it stopped, and two actor processes fill the replay."""

from __future__ import annotations

import io
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest
from support.patience import patient

from storage import Store
from storage.tracker import Tracker
from trainer.config import METHODS, TrainConfig
from trainer.loop import Trainer
from trainer.task_specs import TASK_SPECS

# Small networks and batches so 300 steps take seconds; the maths is the same.
FAST = dict(
    steps=300, learning_starts=150, eval_every=300, eval_episodes=1, eval_max_steps=30,
    log_every=100, checkpoint_every=10_000, policy_hidden=(32, 32), critic_hidden=(32, 32),
    batch_size=8, seq_len=3, num_samples=4, eval_grid=2,
)  # fmt: skip

COMMON_KEYS = {
    "eval/sampled/reward_full", "eval/sampled/reward_last_half", "eval/sampled/penalty_full",
    "eval/sampled/penalty_last_half", "eval/mean/reward_full", "eval/mean/penalty_last_half",
    "critic/q_r_mean", "critic/q_c_mean", "critic/loss", "mpo/temperature", "mpo/kl_mean",
    "mpo/kl_cov", "env/steps_per_s", "learner/updates_per_s",
}  # fmt: skip
LAGRANGE_KEYS = {
    "lagrange/lambda_mean", "lagrange/lambda_std", "lagrange/lambda_min", "lagrange/lambda_max",
    "lagrange/frac_at_max", "lagrange/frac_at_min", "lagrange/margin_mean",
}  # fmt: skip
VELOCITY_CELLS = ("overshoot", "velocity", "penalty_settled")  # Tables II and III


def _tracker(tmp_path: Path) -> Tracker:
    return Tracker.from_uri(f"sqlite:///{tmp_path / 'anycost.db'}", data_dir=tmp_path)


def _latest(tmp_path: Path, run_id: int) -> dict[str, int]:
    with sqlite3.connect(tmp_path / "anycost.db") as db:
        rows = db.execute("SELECT key, step FROM latest_metrics WHERE run_id = ?", (run_id,))
        return dict(rows.fetchall())


def _train(tmp_path: Path, run_id: int | None = None, resume: bool = False, **kw):
    cfg = TrainConfig(**{**FAST, **kw})
    tr = _tracker(tmp_path)
    tr.start_run(
        config=cfg.model_dump(mode="json"), task=cfg.task, method=cfg.method, run_id=run_id
    )
    out = io.StringIO()
    trainer = Trainer(cfg, tr, out=out)
    if resume:
        assert trainer.resume()
    status = trainer.run()
    tr.close()
    return tr.run_id, status, trainer, out.getvalue()


# Every method on the paper's Table I task and every task on the paper's method: 9 runs instead of
# the 24 of the full product. A method's code path (its keys, its reward) does not depend on the
# task, nor a task's (its physics, its velocity keys) on the method.
SMOKE_TASK, SMOKE_METHOD = "cartpole-swingup", "constrained"
SMOKE_CASES = [(SMOKE_TASK, m) for m in METHODS] + [
    (t, SMOKE_METHOD) for t in sorted(TASK_SPECS) if t != SMOKE_TASK
]


@pytest.mark.slow  # trains (in this process): the edit–test loop leaves training to `make test`
@pytest.mark.parametrize(("task", "method"), SMOKE_CASES, ids=[f"{t}-{m}" for t, m in SMOKE_CASES])
def test_every_task_and_method_trains_and_logs(tmp_path, task, method):
    extra = {"alpha": 1e-2} if "penalty" in method else {}
    # the paper's method records its rollouts and λ heatmaps on every task
    record = method == SMOKE_METHOD
    run_id, status, trainer, out = _train(
        tmp_path, task=task, method=method, record_rollouts=record, **extra
    )
    assert status == "succeeded"
    assert trainer.env_steps == 300 and trainer.learner.updates > 0
    keys = _latest(tmp_path, run_id)
    expected = COMMON_KEYS | (LAGRANGE_KEYS if method.startswith("constrained") else set())
    if TASK_SPECS[task].velocity_task:
        expected |= {f"eval/{p}/{k}" for p in ("sampled", "mean") for k in VELOCITY_CELLS}
    assert expected <= keys.keys(), expected - keys.keys()
    assert keys["eval/sampled/reward_full"] == 300
    assert "step 300/300" in out and "ETA" in out
    if record:  # a fixed-target velocity run too: its heatmap sweeps axes of its own
        _assert_heatmap_over(tmp_path, run_id, TASK_SPECS[task].heatmap_axes(conditional=False))


def _assert_heatmap_over(tmp_path: Path, run_id: int, axes) -> None:
    """The run's last λ heatmap artifact is labelled with `axes`, beside its rollout."""
    store = Store(f"sqlite:///{tmp_path / 'anycost.db'}", tmp_path)
    try:
        arts = store.list_artifacts(run_id)
    finally:
        store.close()
    assert any(a.kind == "rerun-rollout" for a in arts), [a.kind for a in arts]
    heatmaps = [a for a in arts if a.kind == "lambda-heatmap"]
    assert heatmaps, "no λ heatmap recorded"
    meta = heatmaps[-1].metadata
    assert (meta["x"]["name"], meta["y"]["name"]) == (axes[0].name, axes[1].name)


@pytest.mark.slow  # trains
def test_conditional_velocity_run_logs_each_target(tmp_path):
    run_id, status, _, _ = _train(
        tmp_path, task="cheetah-velocity", target_range=(0.0, 1.0), record_rollouts=True
    )
    keys = _latest(tmp_path, run_id)
    assert {"eval/sampled/z=0/overshoot", "eval/mean/z=1/reward_full"} <= keys.keys()
    assert "lagrange/margin_mean" in keys
    _assert_heatmap_over(tmp_path, run_id, TASK_SPECS["cheetah-velocity"].heatmap)  # velocity × z


@pytest.mark.slow  # trains twice
def test_resume_continues_the_step_count(tmp_path):
    run_id, _, first, _ = _train(tmp_path, steps=200, learning_starts=50)
    run2, status, second, out = _train(
        tmp_path, run_id=run_id, resume=True, steps=400, learning_starts=50
    )
    assert run2 == run_id and status == "succeeded"
    assert "resumed" in out and "at step 200" in out
    assert second.env_steps == 400
    assert second.learner.updates > first.learner.updates  # optimiser state carried on
    steps = _latest(tmp_path, run_id)
    assert steps["eval/sampled/reward_full"] == 400
    ckpts = _tracker(tmp_path)
    ckpts.start_run(run_id=run_id)
    assert [a["step"] for a in ckpts.list_artifacts(kind="checkpoint")] == [200, 400]
    ckpts.close()


@pytest.mark.slow  # two actor processes
def test_two_actor_processes_fill_the_replay(tmp_path):
    _, status, trainer, _ = _train(tmp_path, actors=2, steps=400, learning_starts=200)
    assert status == "succeeded"
    assert [ring.size > 0 for ring in trainer.replay.rings] == [True, True]
    assert len(trainer.replay) >= 400 and trainer.learner.updates > 0


@pytest.mark.slow  # `python -m trainer` processes
def test_cli_rejects_bad_arguments_with_one_line():
    bad = (["--task", "nope"], ["--method", "fixed-penalty"], ["--steps", "0"], ["--compile", "x"])
    for argv in bad:
        proc = subprocess.run(
            [sys.executable, "-m", "trainer", *argv],
            capture_output=True,
            text=True,
            timeout=patient(60),
        )
        assert proc.returncode == 2
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: --"), proc.stderr


@pytest.mark.slow  # a `python -m trainer` process
def test_compile_on_without_a_cpp_compiler_is_a_one_line_error(tmp_path):
    # PATH without any compiler: torch.compile's CPU backend could not build its kernels.
    env = {**os.environ, "PATH": str(tmp_path)}
    proc = subprocess.run(
        [sys.executable, "-m", "trainer", "--compile", "on", "--data-dir", str(tmp_path)],
        capture_output=True, text=True, timeout=patient(120), env=env,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        "error: --compile: on needs a C++ compiler (g++) for torch.compile; none found"
    )


def test_compile_auto_is_on_for_long_runs_only(monkeypatch):
    import shutil

    from trainer.learner import wants_compile

    monkeypatch.setattr(shutil, "which", lambda name: f"/usr/bin/{name}")
    assert wants_compile(TrainConfig(steps=50_000)) and not wants_compile(TrainConfig(steps=300))
    assert not wants_compile(TrainConfig(steps=50_000, compile="off"))
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert not wants_compile(TrainConfig(steps=200_000))  # auto without a compiler: eager
