"""The training loop's recorder: rollouts, λ(s) heatmaps and the run's training recording.

The loop builds one ``Recorder`` when ``record_rollouts`` is on (``Recorder.create`` returns
None otherwise, and the loop does nothing more) and calls it at three points:

    observer()                 an EpisodeRecorder for the first sampled episode of an evaluation
    after_evaluation(step, u)  write that episode (.rrd + .npz), the λ heatmap (.png, and a
                               tensor on the training recording's ``train_step`` timeline)
    log_metrics(m, step, u)    the run's metrics into the training recording
    close()                    finish the training recording (artifact "rerun/training.rrd")

Artifacts (kinds): "rerun-rollout" rerun/rollout_step_<N>.rrd, "rollout-states"
rerun/rollout_step_<N>.npz, "lambda-heatmap" heatmaps/lambda_step_<N>.png, "rerun-training"
rerun/training.rrd (re-registered after each evaluation, so it can be opened while the run goes).

Live streaming is opt-in per job: the config field ``rerun_live`` or
ANYCOST_RERUN_LIVE=1 (or a port number). The training recording then also serves a gRPC proxy
on 127.0.0.1, rollouts are streamed into it as they are recorded, and an event "rerun-live"
with the URL is logged for the run page. ``seconds`` totals the time spent recording.
"""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from trainer.recording import blueprint, png, rollout
from trainer.scene.heatmap import heatmap_metadata
from trainer.scene.probe import CriticProbe
from trainer.scene.rollout import ARTIFACT_KIND

DEFAULT_HEATMAP_SHAPE = (41, 41)


@dataclass
class RecordingOptions:
    heatmap_shape: tuple[int, int] = DEFAULT_HEATMAP_SHAPE
    """λ grid points (x = the task's first heatmap dimension, y = the second)"""
    heatmap_every: int = 0
    """learner updates between extra heatmaps (0: one per evaluation only)"""
    live: bool = False
    """stream the training recording to a gRPC proxy on 127.0.0.1"""
    live_port: int = 0
    """the proxy's port (0: a free one)"""

    @classmethod
    def from_config(cls, cfg: Any) -> RecordingOptions:
        env = os.environ.get("ANYCOST_RERUN_LIVE", "").strip()
        live = bool(getattr(cfg, "rerun_live", False)) or env not in ("", "0")
        port = int(env) if env.isdigit() and int(env) > 1 else 0
        return cls(live=live, live_port=port)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Recorder:
    def __init__(self, cfg: Any, tracker: Any, learner: Any, options: RecordingOptions) -> None:
        self.cfg, self.tracker, self.options = cfg, tracker, options
        self.probe = CriticProbe(learner.critic, learner.cfg, learner.method)
        self.seconds = 0.0
        self._episode: rollout.EpisodeRecorder | None = None
        self._ref: tuple[np.ndarray, np.ndarray] | None = None  # heatmap reference state
        self._last_heatmap = -1
        self._last_values = np.zeros((0, 0), np.float32)
        self._dir = Path(tempfile.mkdtemp(prefix="anycost-rerun-"))
        self.live_url: str | None = None
        self._start_training_recording()

    @classmethod
    def create(
        cls, cfg: Any, tracker: Any, learner: Any, options: RecordingOptions | None = None
    ) -> Recorder | None:
        """A recorder when ``cfg.record_rollouts`` is on, else None."""
        if not cfg.record_rollouts:
            return None
        return cls(cfg, tracker, learner, options or RecordingOptions.from_config(cfg))

    # --- the training recording ---------------------------------------------------------------
    def _start_training_recording(self) -> None:
        self.training_path = self._dir / "training.rrd"
        self.rec = rr.RecordingStream("anycost", recording_id=f"run{self.tracker.run_id}-training")
        sinks: list = [rr.FileSink(str(self.training_path))]
        if self.options.live:
            port = self.options.live_port or _free_port()
            server = rr.GrpcServerSink(bind_ip="127.0.0.1", port=port)
            sinks.append(server)
            self.live_url = server.uri
        self.rec.set_sinks(*sinks, default_blueprint=blueprint.training_blueprint())
        if self.live_url:
            self.tracker.log_event("rerun-live", {"url": self.live_url})

    def _at(self, env_step: int, updates: int) -> None:
        self.rec.set_time("env_step", sequence=env_step)
        self.rec.set_time("train_step", sequence=updates)

    def log_metrics(self, metrics: dict[str, float], env_step: int, updates: int) -> None:
        t0 = time.perf_counter()
        self._at(env_step, updates)
        for key, value in metrics.items():
            self.rec.log(f"metrics/{key}", rr.Scalars(float(value)))
        every = self.options.heatmap_every
        if every and self._ref is not None and updates - self._last_heatmap >= every:
            self._heatmap(env_step, updates)
        self.seconds += time.perf_counter() - t0

    # --- evaluations --------------------------------------------------------------------------
    def observer(self) -> rollout.EpisodeRecorder:
        self._episode = rollout.EpisodeRecorder()
        return self._episode

    def after_evaluation(self, env_step: int, updates: int) -> None:
        """Write the observed episode and a heatmap; no-op if no episode was observed."""
        t0 = time.perf_counter()
        obs = self._episode
        self._episode = None
        if obs is not None and obs.episode is not None and len(obs.episode):
            ep = obs.episode
            self._ref = (ep.obs[0], ep.goal[0])
            heatmap = self._heatmap(env_step, updates)
            self._write_rollout(ep, obs.model, env_step, heatmap)
            self.seconds += obs.seconds
        self.rec.flush()
        self.tracker.log_artifact(
            self.training_path, kind="rerun-training", step=env_step, name="rerun/training.rrd",
            metadata={"updates": updates, "live_url": self.live_url},
        )  # fmt: skip
        self.seconds += time.perf_counter() - t0

    def _heatmap(self, env_step: int, updates: int) -> str | None:
        """λ' grid → tensor on the training recording and a PNG artifact; its artifact path.

        None where the run has no heatmap: no λ, or no axes to sweep (TaskSpec.heatmap_axes).
        """
        if self._ref is None:
            return None
        shape = self.options.heatmap_shape
        values = self.probe.lambda_grid(*self._ref, shape)
        if values is None:
            return None
        lo, hi = self.probe.lam_min, self.probe.lam_max
        self._at(env_step, updates)
        self.rec.log(blueprint.HEATMAP, self._tensor(values))
        self._last_heatmap = updates
        self._last_values = values
        image = self._dir / "lambda.png"
        png.heatmap_png(image, values, lo, hi)
        assert self.cfg.heatmap_axes is not None  # lambda_grid returned values
        meta = heatmap_metadata(self.cfg.heatmap_axes, shape, lo, hi)
        return self.tracker.log_artifact(
            image, kind="lambda-heatmap", step=env_step, name=f"heatmaps/lambda_step_{env_step}.png",
            metadata={**meta, "updates": updates},
        )  # fmt: skip

    def _dim_names(self) -> list[str]:
        axes = self.cfg.heatmap_axes
        assert axes is not None  # called only for a heatmap drawn
        return [d.name for d in reversed(axes)]  # [y rows, x columns]

    def _tensor(self, values: np.ndarray) -> rr.Tensor:
        value_range = [self.probe.lam_min, self.probe.lam_max]
        return rr.Tensor(values, dim_names=self._dim_names(), value_range=value_range)

    def _write_rollout(
        self, ep: rollout.Episode, model: Any, env_step: int, heatmap: str | None
    ) -> None:
        critic = self.probe.episode(np.stack(ep.obs), np.stack(ep.goal), np.stack(ep.action))
        spec = self.cfg.spec
        rid = f"run{self.tracker.run_id}-step{env_step}"
        hm = None
        if heatmap is not None:
            hm = (self._last_values, self._dim_names(), (self.probe.lam_min, self.probe.lam_max))
        base = f"rerun/rollout_step_{env_step}"
        rrd, npz = self._dir / "rollout.rrd", self._dir / "rollout.npz"
        rollout.write_rrd(rrd, ep, model, critic, spec.cost_names, rid, hm, self.live_url)
        meta = {
            "task": self.cfg.task, "method": self.cfg.method, "env_step": env_step,
            "cost_names": list(spec.cost_names), "control_timestep": spec.control_timestep,
        }  # fmt: skip
        rollout.write_npz(npz, ep, model, critic, self.probe.lam(*ep.states()), meta)
        states = self.tracker.log_artifact(
            npz, kind=ARTIFACT_KIND, step=env_step, name=f"{base}.npz",
            metadata={"episode_steps": len(ep), **meta},
        )  # fmt: skip
        self.tracker.log_artifact(
            rrd, kind="rerun-rollout", step=env_step, name=f"{base}.rrd",
            metadata={"recording_id": rid, "episode_steps": len(ep), "states": states,
                      "heatmap": heatmap, "reward": float(np.mean(ep.reward)),
                      "penalty": float(np.stack(ep.cost).sum(1).mean())},
        )  # fmt: skip

    def close(self) -> None:
        """Finish the training recording, register it, remove the scratch directory."""
        t0 = time.perf_counter()
        self.rec.flush()
        self.rec.disconnect()
        if self.training_path.exists():
            self.tracker.log_artifact(
                self.training_path, kind="rerun-training", name="rerun/training.rrd",
                metadata={"live_url": None},
            )  # fmt: skip
        shutil.rmtree(self._dir, ignore_errors=True)
        self.seconds += time.perf_counter() - t0
