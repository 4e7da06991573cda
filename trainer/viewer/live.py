"""Live mode: the policy drives a MuJoCo simulation in this process, at real time.

For a conditional policy a target-velocity slider sets z (Sec. III-D); the next policy step
observes it. The slider spans the training range and half its width beyond on each side;
values outside the training range are allowed (Table III evaluates them) and marked. Beside the
scene: measured vs target velocity and power over the last seconds, buttons to reset the
episode and to push the body (a random external force for 0.1 s, as in the paper's
perturbation tests), the critic's current λ(s_t, z) with a heatmap of λ over the task's two
heatmap axes (measured velocity × target z) and a marker at the current state, and a Pareto
panel with the run's evaluation points and the live rolling average. A run that is not
conditional simply runs its policy.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import replace
from typing import Any

import numpy as np
import viser

from trainer.scene.heatmap import axis_value, heatmap_image
from trainer.task_specs import HeatmapDim
from trainer.viewer import panels
from trainer.viewer.policy import ViewerPolicy
from trainer.viewer.scene import MujocoScene

WINDOW_S = 5.0  # seconds shown in the charts and averaged for the Pareto point
HEAT_N = 32  # heatmap cells per axis
HEAT_PX = 6  # pixels per cell
HEAT_HZ = 4.0  # heatmap redraws per second when the target is not moving
PLOT_HZ = 10.0
PUSH_S = 0.1
PARETO_PX = 180
MAX_BEHIND_S = 0.25


class LiveViewer:
    def __init__(
        self,
        server: viser.ViserServer,
        policy: ViewerPolicy,
        eval_points: list[tuple[float, float, int]] | None = None,
        seed: int = 0,
    ) -> None:
        self.server, self.policy, self.env = server, policy, policy.env
        self.spec = self.env.spec
        self.physics = self.env.physics
        self.rng = np.random.default_rng(seed)
        self.lock = threading.Lock()
        self.step_ = self.env.reset()
        self.model, self.data = self.physics.model.ptr, self.physics.data.ptr
        self.scene = MujocoScene(server, self.model, self.data)
        self.scene.follow_body = 1 if self.model.nbody > 1 else None
        self.dt = self.spec.control_timestep
        self.sim_steps = 0
        self.episodes = 0
        self.observed_z: float | None = None
        self.target = float(self.env.goal[0]) if policy.conditional else None
        # What the measured signal is held against: z, a fixed target velocity, or the bound r̄
        # of a constrained run (None: nothing to compare, e.g. an unconstrained run).
        self.fixed_ref = None if policy.conditional else (policy.cfg.target or policy.cfg.bound)
        self._pending: list[str] = []  # button presses, applied by the sim loop
        self._push_left = 0
        self._debt = 0.0
        self.clock = 0.0
        n = int(WINDOW_S / self.dt)
        self.hist = {k: deque(maxlen=n) for k in ("t", "measured", "target", "cost")}
        self.eval_points = eval_points or []
        self._last_heat = self._last_plot = 0.0
        self._heat_dirty = True
        self.lam_now = float("nan")
        self.heat_drawn: dict[str, Any] | None = None  # what the λ panel shows now (state())
        self._build_gui()

    # --- GUI -----------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        vel = self.spec.velocity_task
        y_label = "velocity [m/s]" if vel else f"reward [{self.spec.reward_unit}]"
        cost_label = f"{self.spec.cost_names[0]} [{self.spec.cost_units[0]}]"
        with gui.add_folder("Policy"):
            if self.target is not None:
                lo, hi = self.policy.cfg.target_range or self.spec.target_range or (0.0, 1.0)
                w = hi - lo
                self.train_range = (lo, hi)
                self.slider = gui.add_slider(
                    "target z [m/s]", min=round(lo - w / 2, 3), max=round(hi + w / 2, 3),
                    step=0.01, initial_value=round(self.target, 2),
                    marks=((lo, f"{lo:g}"), (hi, f"{hi:g}")),
                    hint=f"trained on z in [{lo:g}, {hi:g}] m/s; outside is extrapolation",
                )  # fmt: skip
                self.slider.on_update(lambda _: self.set_target(float(self.slider.value)))
            else:
                self.slider = None
                gui.add_markdown(f"Not a conditional run: the policy runs as trained "
                                 f"({self.policy.cfg.method}).")  # fmt: skip
            self.status = gui.add_markdown("")
            reset, push = gui.add_button("Reset episode"), gui.add_button("Push")
            reset.on_click(lambda _: self._press("reset"))
            push.on_click(lambda _: self._press("push"))
        with gui.add_folder("Signals"):
            empty = np.zeros(0)
            self.has_ref = self.target is not None or self.fixed_ref is not None
            ref_label = "target" if vel else "bound"
            k = 2 if self.has_ref else 1
            self.chart_v = panels.series_chart(
                gui, y_label, empty, [empty] * k, ["measured", ref_label][:k],
                ["#1f77b4", "#7f7f7f"][:k], "t [s]",
            )  # fmt: skip
            self.chart_c = panels.series_chart(
                gui, cost_label, empty, [empty], [self.spec.cost_names[0]], ["#ff7f0e"], "t [s]"
            )
        with gui.add_folder("Critic"):
            self.lam_text = gui.add_markdown("")
            self.heat = None
            if self.policy.probe.heatmap_available:
                self.heat_axes = self._heat_axes()
                dx, dy = self.heat_axes
                gui.add_markdown(f"λ over {dx.name} (→) × {dy.name} (↑); + = now")
                blank = np.zeros((HEAT_N * HEAT_PX, HEAT_N * HEAT_PX, 3), np.uint8)
                self.heat = gui.add_image(blank, format="png")
                self.heat_caption = gui.add_markdown("")
        with gui.add_folder("Pareto"):
            axis = "velocity error [m/s]" if vel else y_label
            gui.add_markdown(f"x: penalty ({cost_label}), y: {axis}; grey: evaluations, "
                             f"red: live {WINDOW_S:g} s average")  # fmt: skip
            self.pareto = gui.add_image(np.zeros((PARETO_PX, PARETO_PX, 3), np.uint8), format="png")
            self.pareto_caption = gui.add_markdown("")

    def _heat_axes(self) -> tuple[HeatmapDim, HeatmapDim]:
        """The task's heatmap axes, a goal axis widened to the slider's range (so the marker
        stays on the map when z is set outside the training range)."""
        dims = self.policy.cfg.heatmap_axes
        assert dims is not None  # the heatmap panel exists only where one can be drawn
        axes = list(dims)
        for i, d in enumerate(axes):
            if d.kind == "goal" and self.slider is not None:
                axes[i] = replace(d, low=float(self.slider.min), high=float(self.slider.max))
        return axes[0], axes[1]

    def _press(self, what: str) -> None:
        with self.lock:
            self._pending.append(what)

    def set_target(self, z: float) -> None:
        """Set z for the next policy step (also what the slider's callback does)."""
        with self.lock:
            self.target = float(z)
            self._heat_dirty = True

    # --- simulation ----------------------------------------------------------------------------
    def _apply_pending(self) -> None:
        with self.lock:
            pending, self._pending = self._pending, []
            target = self.target
        if target is not None and float(self.env.goal[0]) != target:
            self.env.set_goal(target)
        for what in pending:
            if what == "reset":
                self._reset()
            elif what == "push":
                self._push()

    def _reset(self) -> None:
        self.step_ = self.env.reset()
        self.episodes += 1
        self.data.xfrc_applied[:] = 0.0
        self._push_left = 0
        if self.target is not None:
            self.env.set_goal(self.target)  # reset draws a new z; the slider wins

    def _push(self) -> None:
        """A random force on the first body, ~1.5 g of the whole robot's weight, for PUSH_S."""
        mass = float(self.model.body_subtreemass[1])
        angle = self.rng.uniform(0, 2 * np.pi)
        f = 1.5 * 9.81 * mass * np.array([np.cos(angle), 0.0, abs(np.sin(angle))])
        self.data.xfrc_applied[1, :3] = f
        self._push_left = max(1, int(round(PUSH_S / self.dt)))

    def sim_step(self) -> None:
        """One policy step: observe (state, z), act, step the physics."""
        self._apply_pending()
        goal = self.env.goal
        self.observed_z = float(goal[0]) if len(goal) else None
        action = self.policy.act(self.step_.obs, goal)
        self.step_ = step = self.env.step(action)
        self.sim_steps += 1
        if self._push_left:
            self._push_left -= 1
            if not self._push_left:
                self.data.xfrc_applied[:] = 0.0
        measured = step.info.get("velocity", step.info.get("task_reward", step.reward))
        self.clock += self.dt  # sim seconds since the viewer started, across episodes
        self.hist["t"].append(self.clock)
        self.hist["measured"].append(float(measured))
        self.hist["target"].append(self.observed_z if self.target is not None else self.fixed_ref)
        self.hist["cost"].append(float(step.costs.sum()))
        if step.last:
            self._reset()

    def tick(self, seconds: float) -> None:
        """Catch the simulation up with ``seconds`` of wall-clock time, then redraw.

        Sim time owed is carried over in whole policy steps and capped at MAX_BEHIND_S, so a
        stalled process slows the simulation down instead of racing to catch up.
        """
        self._debt = min(self._debt + seconds, MAX_BEHIND_S)
        n = int(self._debt / self.dt + 1e-9)
        self._debt -= n * self.dt
        for _ in range(n):
            self.sim_step()
        if n:
            self.redraw()

    # --- drawing -------------------------------------------------------------------------------
    def redraw(self) -> None:
        self.scene.update(self.data)
        now = time.monotonic()
        obs, goal = self.step_.obs, self.env.goal
        self.lam_now = float(self.policy.probe.lam(obs, goal))
        if now - self._last_plot >= 1.0 / PLOT_HZ:
            self._last_plot = now
            self._draw_signals()
            self._draw_pareto()
        if self.heat is not None and (self._heat_dirty or now - self._last_heat >= 1 / HEAT_HZ):
            self._last_heat, self._heat_dirty = now, False
            self._draw_heatmap(obs, goal)

    def _draw_signals(self) -> None:
        h = {k: np.asarray(v, np.float64) for k, v in self.hist.items() if k != "target"}
        if self.has_ref:
            self.chart_v.data = (h["t"], h["measured"], np.asarray(self.hist["target"], np.float64))
        else:
            self.chart_v.data = (h["t"], h["measured"])
        self.chart_c.data = (h["t"], h["cost"])
        z = self.observed_z
        outside = (
            self.slider is not None
            and z is not None
            and not (self.train_range[0] <= z <= self.train_range[1])
        )
        mean_v = float(np.mean(h["measured"])) if len(h["measured"]) else float("nan")
        self.status.content = (
            f"sim t {self.data.time:.2f} s · episode {self.episodes} · "
            f"{'velocity' if self.spec.velocity_task else 'reward'} {mean_v:.2f} (avg)"
            + ("" if z is None else f" · z = {z:.2f}")
            + (" · **⚠ outside the training range**" if outside else "")
        )
        lam = "n/a (method has no λ)" if np.isnan(self.lam_now) else f"{self.lam_now:.3g}"
        self.lam_text.content = f"λ(s_t{', z' if z is not None else ''}) = **{lam}**"

    def _draw_heatmap(self, obs: np.ndarray, goal: np.ndarray) -> None:
        assert self.heat is not None
        probe = self.policy.probe
        raw = probe.lambda_grid(obs, goal, (HEAT_N, HEAT_N), self.heat_axes)
        img = heatmap_image(raw, probe.lam_min, probe.lam_max, HEAT_PX)  # log scale in λ
        lam = np.exp(raw)
        lo, hi = float(np.exp(probe.lam_min)), float(np.exp(probe.lam_max))
        dx, dy = self.heat_axes
        size = HEAT_N * HEAT_PX
        col = panels.to_pixel(axis_value(dx, obs, goal), dx.low, dx.high, size, clamp=True)
        row = panels.to_pixel(axis_value(dy, obs, goal), dy.low, dy.high, size, True, True)
        panels.draw_marker(img, row, col, color=(255, 40, 40), r=6)
        self.heat.image = img
        self.heat_drawn = {"marker": [row, col], "lambda_min": float(lam.min()),
                           "lambda_max": float(lam.max()), "lambda_mean": float(lam.mean())}  # fmt: skip
        self.heat_caption.content = (
            f"λ from {lam.min():.3g} to {lam.max():.3g} (log colour scale "
            f"{lo:.2g}…{hi:.3g}); x {dx.low:g}…{dx.high:g}, y {dy.low:g}…{dy.high:g}"
        )

    def live_point(self) -> tuple[float, float] | None:
        """(mean penalty, mean velocity error or reward) over the last WINDOW_S seconds."""
        if not self.hist["cost"]:
            return None
        m = np.asarray(self.hist["measured"])
        y = m
        if self.spec.velocity_task:  # error = measured − target (Table II's overshoot)
            y = m - np.asarray(self.hist["target"], np.float64)
        return float(np.mean(self.hist["cost"])), float(np.mean(y))

    def _draw_pareto(self) -> None:
        pts = [(x, y) for x, y, _ in self.eval_points]
        live = self.live_point()
        allp = pts + ([live] if live else [])
        img = np.full((PARETO_PX, PARETO_PX, 3), 250, np.uint8)
        if not allp:
            self.pareto.image = img
            return
        xs, ys = np.array([p[0] for p in allp]), np.array([p[1] for p in allp])
        pad_x, pad_y = 0.1 * (np.ptp(xs) or 1.0), 0.1 * (np.ptp(ys) or 1.0)
        x0, x1, y0, y1 = xs.min() - pad_x, xs.max() + pad_x, ys.min() - pad_y, ys.max() + pad_y
        for i, (x, y) in enumerate(pts):  # later evaluations darker
            shade = int(200 - 150 * (i + 1) / len(pts))
            r = panels.to_pixel(y, y0, y1, PARETO_PX, flip=True)
            c = panels.to_pixel(x, x0, x1, PARETO_PX)
            img[max(r - 2, 0) : r + 3, max(c - 2, 0) : c + 3] = shade
        if live:
            r = panels.to_pixel(live[1], y0, y1, PARETO_PX, flip=True)
            c = panels.to_pixel(live[0], x0, x1, PARETO_PX)
            panels.draw_marker(img, r, c, color=(220, 30, 30), r=6)
        self.pareto.image = img
        live_txt = "" if not live else f"; live ({live[0]:.3g}, {live[1]:.3g})"
        self.pareto_caption.content = (
            f"{len(pts)} evaluations; x {x0:.3g}…{x1:.3g}, y {y0:.3g}…{y1:.3g}{live_txt}"
        )

    def state(self) -> dict[str, Any]:
        return {
            "mode": "live",
            "conditional": self.policy.conditional,
            "target": self.target,
            "observed_z": self.observed_z,
            "goal": self.env.goal.tolist(),
            "sim_time": float(self.data.time),
            "sim_steps": self.sim_steps,
            "episodes": self.episodes,
            "lambda": None if np.isnan(self.lam_now) else self.lam_now,
            # the signal the chart shows, averaged over its window (what a user reads off it)
            "measured_mean": float(np.mean(self.hist["measured"]))
            if self.hist["measured"]
            else None,
            "window_s": WINDOW_S,
            "heatmap": self.heat_drawn,
            "live_point": self.live_point(),
            "eval_points": len(self.eval_points),
            "qpos": self.data.qpos.tolist(),
            "frames": self.scene.frames,
            "nodes": self.scene.poses(),
        }
