"""A checkpoint is data, never code: a pickle with a ``__reduce__`` payload registered as a run's
checkpoint is refused by the trainer's resume and by the viewer with one line naming the file,
and its payload never runs; the trainer's own checkpoints load under ``weights_only``."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from support.patience import patient

from storage.tracker import Tracker
from trainer.checkpoint import CheckpointError, load_checkpoint
from trainer.config import TrainConfig
from trainer.loop import Trainer

TINY = dict(task="cartpole-swingup", steps=300, policy_hidden=(8,), critic_hidden=(8,))


class _Payload:
    """Unpickling this calls open(marker, "w"): the file appearing means code ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _evil_checkpoint(path: Path, marker: Path) -> Path:
    # Shaped like a real checkpoint, so only the payload can be the reason for a refusal.
    cfg = TrainConfig(**TINY).model_dump(mode="json")
    torch.save({"learner": {"policy": _Payload(marker)}, "config": cfg, "env_steps": 1}, path)
    return path


def _tracker(tmp_path: Path) -> Tracker:
    return Tracker.from_uri(f"sqlite:///{tmp_path / 'anycost.db'}", data_dir=tmp_path)


def test_load_checkpoint_refuses_a_reduce_payload_without_running_it(tmp_path):
    marker = tmp_path / "payload-ran"
    evil = _evil_checkpoint(tmp_path / "evil.pt", marker)
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(evil)
    msg = str(err.value)
    assert str(evil) in msg and "not loaded" in msg and "\n" not in msg, msg
    assert not marker.exists()


def test_the_trainers_own_checkpoint_loads_as_plain_data(tmp_path):
    cfg = TrainConfig(**TINY)
    tracker = _tracker(tmp_path)
    tracker.start_run(config=cfg.model_dump(mode="json"), task=cfg.task, method=cfg.method)
    rel = Trainer(cfg, tracker, out=io.StringIO()).checkpoint()
    state = load_checkpoint(tracker.download_artifact(rel, tmp_path))
    tracker.close()
    assert state["env_steps"] == 0 and state["config"]["task"] == "cartpole-swingup"
    assert {"policy", "critic", "policy_opt", "duals"} <= state["learner"].keys()


@pytest.mark.slow  # a `python -m trainer` process
def test_resume_from_a_planted_checkpoint_exits_2_naming_it(tmp_path):
    marker = tmp_path / "payload-ran"
    cfg = TrainConfig(**TINY)
    tracker = _tracker(tmp_path)
    run_id = tracker.start_run(config=cfg.model_dump(mode="json"), task=cfg.task,
                               method=cfg.method)  # fmt: skip
    evil = _evil_checkpoint(tmp_path / "evil.pt", marker)
    tracker.log_artifact(str(evil), kind="checkpoint", step=100, name="checkpoints/step_100.pt")
    tracker.close()
    proc = subprocess.run(
        [sys.executable, "-m", "trainer", "--task", "cartpole-swingup", "--steps", "300",
         "--policy-hidden", "8", "--critic-hidden", "8", "--run-id", str(run_id), "--resume",
         "--tracking-uri", f"sqlite:///{tmp_path / 'anycost.db'}", "--data-dir", str(tmp_path)],
        capture_output=True, text=True, timeout=patient(120),
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1 and "checkpoints/step_100.pt" in errors[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not marker.exists()


def test_viewer_refuses_a_planted_checkpoint(tmp_path):
    from trainer.viewer.policy import ViewerPolicy

    marker = tmp_path / "payload-ran"
    evil = _evil_checkpoint(tmp_path / "evil.pt", marker)
    with pytest.raises(CheckpointError, match="evil.pt refused"):
        ViewerPolicy(evil)
    assert not marker.exists()
