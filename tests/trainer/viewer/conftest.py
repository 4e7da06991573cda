"""Fixtures for the viewer tests: a tiny trained conditional cheetah run with a recorded
rollout in a real SQLite store, viewer processes on free loopback ports, headless Chromium."""

from __future__ import annotations

import io
import subprocess
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
from support.paths import REPO
from support.patience import patient
from viewer_helpers import viewer_command

# Small networks so training takes seconds; evaluations every 150 steps give two Pareto points.
FAST = dict(
    steps=300, learning_starts=150, eval_every=150, eval_episodes=1, eval_max_steps=30,
    log_every=100, checkpoint_every=10_000, policy_hidden=(32, 32), critic_hidden=(32, 32),
    batch_size=8, seq_len=3, num_samples=4, eval_grid=2,
)  # fmt: skip
ROLLOUT_STEPS = 80


@dataclass
class ViewerData:
    data_dir: Path
    db_url: str
    run_id: int
    """conditional cheetah-velocity run with a checkpoint and a rollout-states artifact"""
    bare_run_id: int
    """a run with no checkpoint"""
    rollout_path: Path


@pytest.fixture(scope="session")
def viewer_data(tmp_path_factory: pytest.TempPathFactory) -> ViewerData:
    from storage.tracker import Tracker
    from trainer.config import TrainConfig
    from trainer.loop import Trainer
    from trainer.scene.rollout import ARTIFACT_KIND, save_rollout
    from trainer.viewer.policy import ViewerPolicy
    from trainer.viewer.record import record_rollout

    d = tmp_path_factory.mktemp("viewer")
    db_url = f"sqlite:///{d / 'anycost.db'}"
    cfg = TrainConfig(**FAST, task="cheetah-velocity", target_range=(0.0, 1.0))
    tracker = Tracker.from_uri(db_url, data_dir=d)
    run_id = tracker.start_run(config=cfg.model_dump(mode="json"), task=cfg.task, method=cfg.method)
    Trainer(cfg, tracker, out=io.StringIO()).run()
    ckpt = tracker.download_artifact(tracker.list_artifacts(kind="checkpoint")[-1]["path"], d)
    rollout = record_rollout(ViewerPolicy(ckpt), ROLLOUT_STEPS, target=0.5)
    path = d / "rollout.npz"
    save_rollout(path, rollout)
    tracker.log_artifact(path, kind=ARTIFACT_KIND, step=300, name="rollouts/eval_300.npz")
    bare = tracker.start_run(task="cheetah-velocity", method="constrained")
    tracker.close()
    return ViewerData(d, db_url, run_id, bare, d / "runs" / str(run_id) / "rollouts/eval_300.npz")


@dataclass
class RunningViewer:
    url: str
    state_url: str
    proc: subprocess.Popen

    def state(self) -> dict:
        return httpx.get(self.state_url, timeout=patient(10)).json()


@pytest.fixture
def start_viewer_at(tmp_path: Path) -> Iterator[Callable[..., tuple[RunningViewer, Callable]]]:
    """Factory: a viewer process over the store in ``data_dir``; (viewer, its log as text)."""
    procs: list[subprocess.Popen] = []

    def start(data_dir: Path, *args: str) -> tuple[RunningViewer, Callable[[], str]]:
        log = tmp_path / f"viewer-{len(procs)}.log"
        db_url = f"sqlite:///{data_dir / 'anycost.db'}"
        with open(log, "wb") as out:
            proc = subprocess.Popen(
                viewer_command(db_url, data_dir, *args), cwd=REPO, stdout=out,
                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            )  # fmt: skip
        procs.append(proc)
        deadline = time.monotonic() + patient(90)
        while time.monotonic() < deadline:
            lines = log.read_text(errors="replace").splitlines()
            urls = {ln.split(" ")[0]: ln.split(" ")[1] for ln in lines
                    if ln.startswith(("viewer: ", "state: "))}  # fmt: skip
            if len(urls) == 2:
                viewer = RunningViewer(urls["viewer:"], urls["state:"], proc)
                return viewer, lambda: log.read_text(errors="replace")
            assert proc.poll() is None, f"viewer exited: {log.read_text()}"
            time.sleep(0.1)
        raise AssertionError(f"viewer did not start: {log.read_text()}")

    yield start
    for proc in procs:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.fixture
def start_viewer(viewer_data: ViewerData, start_viewer_at) -> Callable[..., RunningViewer]:
    """Factory: a viewer process on the session's cheetah run store."""
    return lambda *args: start_viewer_at(viewer_data.data_dir, *args)[0]


@pytest.fixture
def page(browser) -> Iterator[object]:
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    context.set_default_timeout(patient(30_000))
    pg = context.new_page()
    yield pg
    context.close()
