"""What a run records about where it came from (storage/provenance.py) and the process's system
metrics (storage/system_metrics.py), read off this checkout and this process."""

from __future__ import annotations

import os
import platform
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.paths import REPO

from storage.provenance import collect
from storage.system_metrics import ProcessUsage, SystemSampler


def test_provenance_names_the_commit_the_command_and_the_versions() -> None:
    got = collect(REPO)
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True)
    assert got["git_commit"] == head.stdout.strip()
    status = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO,
        capture_output=True, text=True,
    )  # fmt: skip
    assert got["git_dirty"] == ("true" if status.stdout.strip() else "false")
    assert got["python"] == platform.python_version()
    assert got["torch"] and got["mujoco"] and got["numpy"] and got["host"]


def test_the_command_line_is_recorded_with_its_secrets_masked(tmp_path: Path) -> None:
    """A script run with a known command line: what it was started with, secrets masked."""
    script = tmp_path / "train.py"
    script.write_text("from storage.provenance import collect; print(collect()['command'])")
    argv = [sys.executable, str(script), "--lr", "3e-4", "--api-token", "s3cret",
            "--db=postgresql://me:pw@db:5432/x", "--wandb-key=abc", "out dir"]  # fmt: skip
    done = subprocess.run(
        argv, capture_output=True, text=True, check=True, cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )  # fmt: skip
    recorded = shlex.split(done.stdout.strip())
    assert recorded == [sys.executable, str(script), "--lr", "3e-4", "--api-token", "***",
                        "--db=postgresql://me:***@db:5432/x", "--wandb-key=***", "out dir"]  # fmt: skip
    assert "s3cret" not in done.stdout and "pw@" not in done.stdout


def test_outside_a_checkout_there_is_no_commit(tmp_path: Path) -> None:
    got = collect(tmp_path)
    assert "git_commit" not in got and "git_dirty" not in got and got["python"]


def test_process_usage_sees_this_process_work_and_hold_memory() -> None:
    usage = ProcessUsage()
    t, cpu = time.monotonic(), time.process_time()
    while time.process_time() - cpu < 0.3:  # 0.3 s of this process's CPU, however loaded the box
        sum(range(1000))
    held = bytearray(64 * 2**20)  # 64 MiB touched
    held[::4096] = b"x" * len(held[::4096])
    got = usage.sample()
    # the share of a core it used, as the OS counted it (a busy machine lowers it, not to 0)
    used = 100.0 * (time.process_time() - cpu) / (time.monotonic() - t)
    assert got["sys/cpu_percent"] == pytest.approx(used, rel=0.2, abs=5.0) and used > 1
    assert got["sys/rss_mb"] > 64
    del held


def test_the_sampler_logs_at_whole_seconds_since_it_started() -> None:
    logged: list[tuple[dict, int]] = []
    sampler = SystemSampler(lambda m, step: logged.append((m, step)), interval_s=0.2)
    sampler.start()
    time.sleep(1.1)
    sampler.stop()
    assert len(logged) >= 3
    assert [step for _, step in logged] == sorted(step for _, step in logged)
    assert all({"sys/cpu_percent", "sys/rss_mb"} <= m.keys() for m, _ in logged)
    with pytest.raises(ValueError, match="> 0"):
        SystemSampler(lambda m, s: None, interval_s=0)
