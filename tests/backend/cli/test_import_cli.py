"""`anycost import …` as a user types it: into a local store and into a running server over
HTTP, a second import skipping what is there, and bad input as one line with exit code 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from support import optional
from support.paths import REPO
from support.patience import patient

pytestmark = pytest.mark.slow  # the command in a process of its own; one test starts a server


def anycost(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "backend.cli", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=patient(120))  # fmt: skip


@pytest.fixture
def logdir(tmp_path: Path) -> Path:
    root = tmp_path / "old-runs"
    for lr in (0.01, 0.1):
        w = optional.tensorboard().SummaryWriter(str(root / f"lr-{lr}"))
        for step in range(3):
            w.add_scalar("loss", lr * step, step)
        w.add_hparams({"lr": lr}, {"hparam/loss": 2 * lr})
        w.close()
    return root


def test_import_into_a_local_store_then_again(logdir: Path, tmp_path: Path) -> None:
    to = f"sqlite:///{tmp_path / 'data' / 'anycost.db'}"
    r = anycost("import", "tensorboard", str(logdir), "--to", to, "--experiment", "legacy")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[-1] == "2 runs imported, 0 already there"
    assert any(line.startswith("imported lr-0.01 as run ") and "(4 points)" in line
               for line in lines)  # fmt: skip
    r = anycost("import", "tensorboard", str(logdir), "--to", to)
    assert r.returncode == 0 and r.stdout.splitlines()[-1] == "0 runs imported, 2 already there"


def test_import_into_a_running_server(logdir: Path, live_server) -> None:
    r = anycost("import", "tensorboard", str(logdir), "--to", live_server.url)
    assert r.returncode == 0, r.stderr
    runs = httpx.get(f"{live_server.url}/api/runs", params={"filter": "params.lr = 0.1"}).json()
    assert [run["name"] for run in runs["data"]] == ["lr-0.1"]
    assert runs["data"][0]["summary"]["loss"]["count"] == 3


@pytest.mark.parametrize(
    ("args", "mentions"),
    [
        (("import",), "source"),
        (("import", "tensorboard", "/no/such/dir"), "/no/such/dir: no such directory"),
        (("import", "mlflow"), "--tracking-uri"),
        (("import", "tensorboard", ".", "--to", "ftp://x"), "--to: unsupported tracking URI"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args: tuple[str, ...], mentions: str) -> None:
    r = anycost(*args)
    assert r.returncode == 2, r
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("anycost import")
    assert mentions in r.stderr and "Traceback" not in r.stderr


def test_a_directory_without_event_files_is_said_so(tmp_path: Path) -> None:
    r = anycost("import", "tensorboard", str(tmp_path), "--to", f"sqlite:///{tmp_path / 'a.db'}")
    assert r.returncode == 2 and "no TensorBoard event files" in r.stderr
