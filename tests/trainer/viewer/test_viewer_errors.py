"""Bad input on the command line: one line on stderr and exit code 2, no traceback."""

from __future__ import annotations

import subprocess

import pytest
from support.patience import patient
from viewer_helpers import viewer_command

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]  # viewer processes


def _run(viewer_data, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        viewer_command(viewer_data.db_url, viewer_data.data_dir, *args),
        capture_output=True,
        text=True,
        timeout=patient(90),
    )


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--run", "9999", "--mode", "live"], "run 9999 not found"),
        (["--mode", "live"], "--run"),
        (["--run", "1", "--mode", "fly"], "--mode"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(viewer_data, args, says):
    proc = _run(viewer_data, *args)
    assert proc.returncode == 2
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1 and says in errors[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_missing_checkpoint_exits_2(viewer_data):
    bare = _run(viewer_data, "--run", str(viewer_data.bare_run_id), "--mode", "live")
    assert bare.returncode == 2 and "no checkpoint" in bare.stderr, bare.stderr
    given = _run(viewer_data, "--run", str(viewer_data.run_id), "--checkpoint", "/no/such.pt")
    assert given.returncode == 2 and "/no/such.pt" in given.stderr, given.stderr
    assert "Traceback" not in bare.stderr + given.stderr


def test_anycost_view_runs_the_viewer_cli(viewer_data):
    # `anycost view …` execs `python -m trainer.viewer …`: same errors, same exit code.
    cmd = viewer_command(viewer_data.db_url, viewer_data.data_dir, "--run", "9999")
    proc = subprocess.run(
        [cmd[0], "-m", "backend.cli", "view", *cmd[3:]],
        capture_output=True,
        text=True,
        timeout=patient(90),
    )
    assert proc.returncode == 2 and "error: run 9999 not found" in proc.stderr, proc.stderr
