"""The `anycost` command: bad arguments are one line and exit code 2; `train` hands over to the
trainer's own CLI. (`anycost serve` itself runs in the live-server fixture of the other tests.)"""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest
from support.paths import REPO
from support.patience import patient

pytestmark = pytest.mark.slow  # every test runs the `anycost` command in a process of its own


def anycost(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "backend.cli", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=patient(120),
        env=env,
    )


@pytest.mark.parametrize(
    ("args", "mentions"),
    [
        ((), "command"),
        (("frobnicate",), "frobnicate"),
        (("serve", "--port", "eighty"), "--port"),
        (("serve", "--port", "70000"), "port"),
        (("serve", "--bogus"), "--bogus"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2(args: tuple[str, ...], mentions: str) -> None:
    r = anycost(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert mentions in lines[0] and "Traceback" not in r.stderr


def test_unusable_database_is_one_line_and_exit_2(tmp_path: Path) -> None:
    r = anycost("serve", "--data-dir", str(tmp_path), "--database-url", "nosuchdb://nowhere/x")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "nosuchdb" in lines[0], r.stderr


def test_train_hands_its_arguments_to_the_trainer() -> None:
    # exec'ed as `python -m trainer …`: the trainer's own parser answers, with its own prog name.
    r = anycost("train", "--help")
    assert r.returncode == 0, r.stderr
    assert "python -m trainer" in r.stdout and "--task" in r.stdout
    bad = anycost("train", "--steps", "many")
    assert bad.returncode == 2 and "--steps" in bad.stderr


def test_help_lists_the_commands() -> None:
    r = anycost("--help")
    assert r.returncode == 0 and "serve" in r.stdout and "train" in r.stdout


def test_busy_port_is_one_line_and_exit_2(tmp_path: Path) -> None:
    with socket.create_server(("127.0.0.1", 0)) as busy:
        port = busy.getsockname()[1]
        r = anycost("serve", "--port", str(port), "--data-dir", str(tmp_path))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"127.0.0.1:{port}" in lines[0], r.stderr
