"""Replay mode: scrub a recorded rollout (``trainer.scene.rollout`` format) step by step.

A "step" slider is the timeline; play/pause advances it by wall-clock time × speed
(0.25×–4×), "◀ step" / "step ▶" move it by one. Each step's qpos/qvel go through mj_forward
and the scene is posed from the result. Beside it: the current reward, cost and λ(s_t), and
small uPlot charts of the three over the episode with a marker at the current step.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import mujoco
import numpy as np
import viser

from trainer.scene.rollout import Rollout, RolloutError
from trainer.viewer import panels
from trainer.viewer.scene import MujocoScene

SPEEDS = ("0.25x", "0.5x", "1x", "2x", "4x")
PLOT_HZ = 10.0  # charts redraw at most this often while playing (each redraw sends the series)


class ReplayViewer:
    def __init__(
        self,
        server: viser.ViserServer,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        rollout: Rollout,
        units: dict[str, str] | None = None,
    ) -> None:
        if rollout.qpos.shape[1] != model.nq or rollout.qvel.shape[1] not in (0, model.nv):
            raise RolloutError(
                f"rollout has qpos of width {rollout.qpos.shape[1]}, the model needs {model.nq}"
            )
        self.server, self.model, self.data, self.rollout = server, model, data, rollout
        self.lock = threading.RLock()  # slider callbacks re-enter show() from tick()
        self._pose(0)
        self.scene = MujocoScene(server, model, data)
        self.scene.follow_body = 1 if model.nbody > 1 else None
        self.playing = False
        self.shown = -1
        self.play_time = float(rollout.time[0])
        self._last_plot = 0.0
        units = units or {}
        n = len(rollout)
        gui = server.gui
        with gui.add_folder("Timeline"):
            self.slider = gui.add_slider("step", min=0, max=max(n - 1, 1), step=1, initial_value=0)
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.speed = gui.add_button_group("speed", SPEEDS)
            self.speed_value = 1.0
            back, fwd = gui.add_button("◀ step"), gui.add_button("step ▶")
            self.info = gui.add_markdown("")
        self.play.on_click(lambda _: self.toggle())
        self.speed.on_click(lambda ev: self._set_speed(ev.target.value))
        back.on_click(lambda _: self.step_by(-1))
        fwd.on_click(lambda _: self.step_by(1))
        self.slider.on_update(lambda _: self.show(int(self.slider.value)))
        x = np.arange(n, dtype=np.float64)
        self.charts: list[tuple[str, viser.GuiUplotHandle]] = []
        with gui.add_folder("Episode"):
            for key, color in (("reward", "#1f77b4"), ("cost", "#ff7f0e"), ("lambda", "#2ca02c")):
                y = rollout.series[key]
                if np.isnan(y).all():
                    continue  # e.g. λ of a method without one
                y = np.nan_to_num(y)  # a NaN makes viser's uPlot draw nothing
                title = f"{key} [{units[key]}]" if key in units else key
                chart = panels.series_chart(gui, title, x, [y], [key], [color], "step", cursor_at=0)
                self.charts.append((key, chart))
        self.show(0)

    # --- controls ------------------------------------------------------------------------------
    def _set_speed(self, label: str) -> None:
        self.speed_value = float(label.rstrip("x"))

    def toggle(self) -> None:
        if not self.playing and self.shown >= len(self.rollout) - 1:
            self.slider.value = 0  # play again from the start
        self.playing = not self.playing
        self.play.label = "Pause" if self.playing else "Play"
        self.play.icon = viser.Icon.PLAYER_PAUSE if self.playing else viser.Icon.PLAYER_PLAY

    def step_by(self, k: int) -> None:
        self.slider.value = int(np.clip(int(self.slider.value) + k, 0, len(self.rollout) - 1))

    # --- drawing -------------------------------------------------------------------------------
    def _pose(self, t: int) -> None:
        self.data.qpos[:] = self.rollout.qpos[t]
        if self.rollout.qvel.shape[1]:
            self.data.qvel[:] = self.rollout.qvel[t]
        self.data.time = float(self.rollout.time[t])
        mujoco.mj_forward(self.model, self.data)

    def show(self, t: int) -> None:
        """Pose the scene at step ``t`` and redraw the panels (charts at PLOT_HZ while playing)."""
        t = int(np.clip(t, 0, len(self.rollout) - 1))
        with self.lock:
            if t != self.shown:
                self._pose(t)
                self.scene.update(self.data)
                self.shown = t
            if not self.playing:  # a scrub or a step: playback resumes from here
                self.play_time = float(self.rollout.time[t])
            plots = not self.playing or time.monotonic() - self._last_plot >= 1.0 / PLOT_HZ
            s = {k: v[t] for k, v in self.rollout.series.items()}
            self.info.content = (
                f"**t = {self.rollout.time[t]:.2f} s** (step {t}/{len(self.rollout) - 1})  \n"
                f"reward {s['reward']:.3f} · cost {s['cost']:.3f} · λ(s_t) {s['lambda']:.3g}"
                + ("" if np.isnan(s["goal"]) else f" · z {s['goal']:.2f}")
            )
            if plots:
                for _, chart in self.charts:
                    x, y = chart.data[:2]
                    chart.data = (x, y, panels.cursor_series(len(x), t))
                self._last_plot = time.monotonic()

    def tick(self, dt: float) -> None:
        """Advance playback by ``dt`` wall-clock seconds (called by the serving loop)."""
        with self.lock:
            if not self.playing:
                return
            times = self.rollout.time
            self.play_time += dt * self.speed_value
            t = int(np.searchsorted(times, self.play_time, side="right") - 1)
            if t >= len(times) - 1:
                t = len(times) - 1
                self.toggle()  # stop at the end, as a video player does
            if t != self.shown:
                self.slider.value = t  # runs show(t) through the slider's callback

    def state(self) -> dict[str, Any]:
        return {
            "mode": "replay",
            "step": self.shown,
            "steps": len(self.rollout),
            "playing": self.playing,
            "speed": self.speed_value,
            "time": float(self.rollout.time[max(self.shown, 0)]),
            "values": {k: _num(v[max(self.shown, 0)]) for k, v in self.rollout.series.items()},
            "qpos": self.data.qpos.tolist(),
            "frames": self.scene.frames,
            "nodes": self.scene.poses(),
        }


def _num(v: float) -> float | None:
    return None if np.isnan(v) else float(v)
