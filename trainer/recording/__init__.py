"""Rerun recordings of a run: evaluation rollouts, λ(s) heatmaps, training series.

    scene.py      MuJoCo geoms → Rerun archetypes (every geom type), body poses per step
    rollout.py    one evaluation episode → .rrd (scene, series) and .npz (states, for viser)
    png.py        λ(s) heatmaps as PNG files
    blueprint.py  default layouts of the rollout and training recordings
    recorder.py   what the training loop calls (off unless ``record_rollouts``)

The sweep-level (penalty, reward) Pareto recording is the backend's (backend/services/pareto.py).

What the viser viewer shows too comes from ``trainer/scene/``: the geoms' colours and meshes,
the λ heatmap grid and its colour map, the critic probe (Q_r, Q_c and the clamped λ') and the
.npz rollout format.

This package's ``__init__`` imports nothing at import time, so torch-free modules (scene, png,
blueprint) can be imported without torch, and a trainer that does not record never imports
rerun (which takes seconds on a busy machine).
"""

from __future__ import annotations

from typing import Any


def create_recorder(cfg: Any, tracker: Any, learner: Any) -> Any:
    """The run's ``recorder.Recorder`` when recording or live streaming is on, else None."""
    if not (cfg.record_rollouts or getattr(cfg, "rerun_live", False)):
        return None
    from trainer.recording.recorder import Recorder

    return Recorder.create(cfg, tracker, learner)
