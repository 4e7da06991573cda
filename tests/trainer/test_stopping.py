"""A trainer process asked to stop: repeated SIGTERMs (what a SIGKILLed server's parent-death
signal delivers) cannot cut its checkpoint short, and a trainer killed outright is resumed with
every metric step stored once."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from support.patience import patient
from test_smoke import FAST

from backend.jobs.command import config_args

REPO = Path(__file__).resolve().parents[2]
# slow: real `python -m trainer` processes. The timeout guards against a hang, not speed: each
# test starts two or three trainers (≈5 s of imports each), which took over 120 s on a loaded
# 2-core machine.
pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


def _trainer(data: Path, *extra: str, **config: Any) -> subprocess.Popen:
    # compile off: the long runs here (10**6 steps) would otherwise compile first (compile=auto)
    cmd = [sys.executable, "-m", "trainer", *config_args({**FAST, "compile": "off", **config})]
    cmd += ["--data-dir", str(data), *extra]
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(
        cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def _read_until(proc: subprocess.Popen, done: Callable[[str], bool]) -> list[str]:
    lines: list[str] = []
    assert proc.stdout is not None
    for line in proc.stdout:
        lines.append(line.rstrip("\n"))
        if done(line):
            return lines
    raise AssertionError(f"trainer ended ({proc.wait()}) first:\n" + "\n".join(lines))


def _query(data: Path, sql: str, *args: Any) -> list[tuple]:
    with sqlite3.connect(data / "anycost.db") as db:
        return db.execute(sql, args).fetchall()


def _duplicates(data: Path, run: int) -> int:
    """(key, step) pairs stored more than once, over every chunk of the run."""
    import numpy as np

    rows = _query(data, "SELECT key, steps FROM metrics WHERE run_id = ?", run)
    pairs = [(k, int(s)) for k, blob in rows for s in np.frombuffer(blob, "<i8")]
    return len(pairs) - len(set(pairs))


def test_two_sigterms_10_ms_apart_still_end_with_a_checkpoint(tmp_path: Path) -> None:
    data = tmp_path / "data"
    # no learner updates: the env steps fly, and the stop lands mid-run
    proc = _trainer(data, steps=1_000_000, learning_starts=1_000_000, log_every=500)
    try:
        _read_until(proc, lambda line: line.startswith("step 1000/"))
        proc.send_signal(signal.SIGTERM)
        time.sleep(0.01)
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=patient(60))
    finally:
        proc.kill()
    assert proc.returncode == 0, out
    lines = out.strip().splitlines()
    stop = next(x for x in lines if x.startswith("stopping (SIGTERM): writing a checkpoint at"))
    step = int(stop.rsplit(" ", 1)[1])
    assert lines[-1] == f"cancelled at step {step} (ignored 1 more SIGTERM)"
    ((status,),) = _query(data, "SELECT status FROM runs WHERE id = 1")
    assert status == "cancelled"
    ckpts = _query(data, "SELECT step, path FROM artifacts WHERE kind = 'checkpoint'")
    assert ckpts == [(step, f"checkpoints/step_{step}.pt")]
    assert (data / "runs" / "1" / f"checkpoints/step_{step}.pt").stat().st_size > 0


def test_ctrl_c_twice_quits_without_waiting_for_the_checkpoint(tmp_path: Path) -> None:
    data = tmp_path / "data"
    proc = _trainer(data, steps=1_000_000, learning_starts=1_000_000, log_every=500)
    try:
        _read_until(proc, lambda line: line.startswith("step 1000/"))
        proc.send_signal(signal.SIGINT)
        _read_until(proc, lambda line: line.startswith("stopping (SIGINT)"))
        proc.send_signal(signal.SIGINT)  # while it writes the checkpoint
        out, _ = proc.communicate(timeout=patient(60))
    finally:
        proc.kill()
    assert proc.returncode == 130, out
    assert "interrupted: quit without writing a checkpoint" in out and "Traceback" not in out
    ((status,),) = _query(data, "SELECT status FROM runs WHERE id = 1")
    assert status == "cancelled"


def test_a_trainer_killed_past_its_checkpoint_resumes_without_duplicate_points(
    tmp_path: Path,
) -> None:
    data = tmp_path / "data"
    config: dict[str, Any] = dict(
        learning_starts=100, log_every=20, checkpoint_every=200, updates_per_step=0.25
    )
    first = _trainer(data, steps=1_000_000, eval_every=1_000_000, **config)
    try:
        _read_until(first, lambda line: line.startswith("step 220/"))
        # Kill it once the tracker (it writes once a second) stored two intervals past the last
        # checkpoint: the next checkpoint is 160 steps away, far more than the poll's latency.
        deadline = time.monotonic() + patient(60)
        while time.monotonic() < deadline:
            ((stored,),) = _query(data, "SELECT max(step_max) FROM metrics")
            ((ckpt,),) = _query(data, "SELECT max(step) FROM artifacts WHERE kind = 'checkpoint'")
            if ckpt and stored >= ckpt + 40:
                break
            time.sleep(0.02)
        first.kill()  # no checkpoint, no final status: a crash
        first.wait(10)
    finally:
        first.kill()
    ((ckpt,),) = _query(data, "SELECT max(step) FROM artifacts WHERE kind = 'checkpoint'")
    ((stored,),) = _query(data, "SELECT max(step_max) FROM metrics")
    assert stored > ckpt  # the dead attempt left points after its last checkpoint

    end = ckpt + 100  # the resumed attempt's last step, where it evaluates once
    second = _trainer(data, "--run-id", "1", "--resume", steps=end, eval_every=end, **config)
    out, _ = second.communicate(timeout=patient(100))
    assert second.returncode == 0, out
    assert f"resumed from checkpoints/step_{ckpt}.pt at step {ckpt}; discarded" in out
    assert f"succeeded at step {end}" in out
    assert _duplicates(data, 1) == 0
    ((step, count),) = _query(
        data, "SELECT step, count FROM latest_metrics WHERE key = 'env/steps_per_s'"
    )
    assert (step, count) == (end, end // 20)  # one point per log interval, none twice
    ((evals,),) = _query(
        data, "SELECT count FROM latest_metrics WHERE key = 'eval/sampled/reward_full'"
    )
    assert evals == 1  # the periodic evaluation at the last step, not repeated as a final one
