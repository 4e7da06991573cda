"""`anycost.start_run` from a user's own script (storage/client.py), on a real SQLite store: what
it logs lands in the store, and the run ends succeeded, failed (with the message) or killed
(Ctrl-C, SIGTERM) as the script does, with or without a `with` block."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from support.paths import REPO
from support.patience import patient

import anycost
from storage import Store


@pytest.fixture
def uri(tmp_path: Path) -> str:
    return f"sqlite:///{tmp_path / 'lab.db'}"


def _store(tmp_path: Path) -> Store:
    return Store(f"sqlite:///{tmp_path / 'lab.db'}", tmp_path)


def _steps(store: Store, run_id: int, key: str) -> list[int]:
    return store.read_full(run_id, [key])[key].steps.tolist()


def _script(tmp_path: Path, body: str, **env: str) -> subprocess.Popen:
    """`body` as a script of its own (a user's), its run in tmp_path's store."""
    path = tmp_path / "script.py"
    path.write_text("import anycost, time, sys\n" + textwrap.dedent(body))
    return subprocess.Popen(
        [sys.executable, str(path)], cwd=tmp_path, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True,
        env={**os.environ, "PYTHONPATH": str(REPO),
             "ANYCOST_TRACKING_URI": f"sqlite:///{tmp_path / 'lab.db'}", **env},
    )  # fmt: skip


def test_what_a_script_logs_is_stored_and_the_run_succeeds(uri: str, tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("hello")
    with anycost.start_run(
        name="baseline", experiment="my-sweep", config={"lr": 3e-4}, tags=["mine"],
        tracking_uri=uri, data_dir=tmp_path,
    ) as run:  # fmt: skip
        for v in (1.0, 0.5, 0.25):
            run.log_metric("loss", v)  # no step: the key's own counter 0, 1, 2
        run.log_metrics({"reward": 10.0, "loss": 0.2}, step=10)
        run.log_metric("loss", 0.1)  # after an explicit step: 11
        run.log_params({"model": {"hidden": 32}})
        run.set_tags({"dataset": "sine"})
        run.log_artifact(tmp_path / "notes.txt")
        run.log_image("sample", np.linspace(0, 1, 12).reshape(3, 4), step=10)
        assert run.status == "running"
    assert run.status == "succeeded"

    store = _store(tmp_path)
    stored = store.get_run(run.id)
    assert stored.status == "succeeded" and stored.name == "baseline"
    assert stored.config == {"lr": 3e-4} and stored.tags == ["mine", "dataset=sine"]
    assert store.get_experiment(stored.experiment_id).name == "my-sweep"
    assert _steps(store, run.id, "loss") == [0, 1, 2, 10, 11]
    assert store.read_full(run.id, ["loss"])["loss"].values.tolist() == [1.0, 0.5, 0.25, 0.2, 0.1]
    assert store.get_params(run.id)["model.hidden"] == "32"
    arts = {a.path: a for a in store.list_artifacts(run.id)}
    assert arts["notes.txt"].kind == "file"
    image = store.artifact_file(run.id, "images/sample_step_10.png")
    assert arts["images/sample_step_10.png"].kind == "image"
    assert image.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    store.close()


def test_a_run_records_its_provenance_and_system_metrics(uri: str, tmp_path: Path) -> None:
    with anycost.start_run(tracking_uri=uri, data_dir=tmp_path, system_metrics_every=0.2) as run:
        time.sleep(1.0)
    store = _store(tmp_path)
    params = store.get_params(run.id)
    assert params["provenance.python"] and params["provenance.host"]
    assert params["provenance.command"]  # its content: tests/storage/test_provenance.py
    assert len(_steps(store, run.id, "sys/rss_mb")) >= 2  # sampled on its own thread
    store.close()


def test_a_figure_is_stored_as_a_png(uri: str, tmp_path: Path) -> None:
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1], [1, 0])
    with anycost.start_run(tracking_uri=uri, data_dir=tmp_path) as run:
        path = run.log_figure("fit", fig)
    store = _store(tmp_path)
    assert path == "figures/fit.png"
    png = plt.imread(store.artifact_file(run.id, path))
    assert png.shape[:2] == (200, 200)  # 2 in at matplotlib's 100 dpi
    store.close()


def test_an_exception_fails_the_run_with_its_message(uri: str, tmp_path: Path) -> None:
    run = anycost.start_run(tracking_uri=uri, data_dir=tmp_path)
    with pytest.raises(ValueError, match="diverged"), run:
        run.log_metric("loss", float("nan"))
        raise ValueError("loss diverged")
    store = _store(tmp_path)
    assert store.get_run(run.id).status == "failed"
    (event,) = store.list_events(run.id, kind="error")
    assert event.payload == {"message": "ValueError: loss diverged"}
    assert store.read_full(run.id, ["loss"])["loss"].steps.tolist() == [0]  # nothing lost
    store.close()


def test_ctrl_c_kills_the_run(uri: str, tmp_path: Path) -> None:
    run = anycost.start_run(tracking_uri=uri, data_dir=tmp_path)
    with pytest.raises(KeyboardInterrupt), run:
        raise KeyboardInterrupt
    store = _store(tmp_path)
    assert store.get_run(run.id).status == "killed"
    store.close()


@pytest.mark.parametrize(("code", "status"), [(0, "succeeded"), (None, "succeeded"), (2, "failed")])
def test_sys_exit_in_the_block_ends_the_run_by_its_status(
    uri: str, tmp_path: Path, code: int | None, status: str
) -> None:
    run = anycost.start_run(tracking_uri=uri, data_dir=tmp_path)
    with pytest.raises(SystemExit), run:
        sys.exit(code)  # argparse's --help, a CLI's error exit
    store = _store(tmp_path)
    assert store.get_run(run.id).status == status
    store.close()


def test_bad_input_is_a_clear_error(uri: str, tmp_path: Path) -> None:
    with anycost.start_run(tracking_uri=uri, data_dir=tmp_path) as run:
        with pytest.raises(FileNotFoundError, match="no file"):
            run.log_artifact(tmp_path / "missing.pt")
        with pytest.raises(ValueError, match="an image is"):
            run.log_image("x", np.zeros((2, 3, 5)))
        with pytest.raises(ValueError, match="step must be"):
            run.log_metric("loss", 1.0, step=-1)


def test_sigterm_kills_the_run_and_the_script_exits_143(tmp_path: Path) -> None:
    proc = _script(tmp_path, """
        run = anycost.start_run(name="long")
        for step in range(10**6):
            run.log_metric("loss", 1.0 / (step + 1))
            if step == 20:
                print("logging", flush=True)
            time.sleep(0.01)
    """)  # fmt: skip
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "logging"
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=patient(30)) == 143
    store = _store(tmp_path)
    (run,) = store.list_runs()[0]
    assert run.status == "killed" and len(_steps(store, run.id, "loss")) > 20  # none lost
    store.close()


@pytest.mark.parametrize(
    ("ending", "status"),
    [("pass", "succeeded"), ("raise RuntimeError('out of memory')", "failed")],
)
def test_a_run_without_with_ends_when_the_script_does(
    tmp_path: Path, ending: str, status: str
) -> None:
    proc = _script(tmp_path, f"""
        run = anycost.start_run(name="no-with")
        run.log_metric("x", 1.0)
        {ending}
    """)  # fmt: skip
    out, _ = proc.communicate(timeout=patient(60))
    store = _store(tmp_path)
    (run,) = store.list_runs()[0]
    assert run.status == status, out
    if status == "failed":
        assert "out of memory" in out  # the traceback is still printed
        (event,) = store.list_events(run.id, kind="error")
        assert event.payload["message"] == "RuntimeError: out of memory"
    store.close()


@pytest.mark.slow  # trains a small network in a process of its own
def test_the_example_script_logs_a_training_run(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(REPO / "examples" / "train_torch.py"), "--steps", "120"],
        cwd=tmp_path, capture_output=True, text=True, timeout=patient(120),
        env={**os.environ, "ANYCOST_TRACKING_URI": f"sqlite:///{tmp_path / 'lab.db'}"},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    store = _store(tmp_path)
    (run,) = store.list_runs()[0]
    assert run.status == "succeeded" and run.config["steps"] == 120
    assert _steps(store, run.id, "train/loss") == list(range(120))
    assert _steps(store, run.id, "val/loss") == [0, 50, 100, 119]
    loss = store.read_full(run.id, ["train/loss"])["train/loss"].values
    assert loss[-1] < loss[0] / 2  # it learned
    kinds = {a.kind for a in store.list_artifacts(run.id)}
    assert {"model", "figure"} <= kinds
    store.close()


@pytest.mark.slow  # a real `anycost serve`
def test_a_script_logs_to_a_running_server_over_http(live_server, tmp_path: Path) -> None:
    with anycost.start_run(name="over-http", tracking_uri=live_server.url, data_dir=tmp_path) as run:  # fmt: skip
        run.log_metrics({"loss": 0.5, "acc": 0.9})
        run.set_tags(["remote"])
    got = live_server.client.get(f"/api/runs/{run.id}").json()
    assert got["status"] == "succeeded" and got["tags"] == ["remote"]
    assert got["summary"]["loss"]["latest"] == 0.5
