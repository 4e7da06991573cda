"""A sweep's reward/penalty Pareto plot as a Rerun recording: one point per run and evaluation.

`pareto_points` reads the points from the store (eval/penalty and eval/reward at each evaluation
step of each run); `write_pareto` draws them into an .rrd file, which the API serves at
/api/rerun/experiments/{id}/pareto.rrd and /api/rerun/sweeps/{id}/pareto.rrd.

Rerun 0.41 has no XY plot view (its time series always plot against time), so the plot is
drawn in a 2D view: axes with ticks and numbered labels, points coloured by method and
labelled with method and α, the latest evaluation of each run drawn larger, and a markdown
table of the same numbers beside it. The ``eval_step`` timeline adds each evaluation at its
env step, so scrubbing it shows the front filling in.

    x: penalty per step (sum of the costs, Table I "penalty")    y: reward per step
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from storage import Store
from storage.series import Series

WIDTH, HEIGHT, MARGIN = 800.0, 500.0, 70.0
"""canvas size of the plot area and the room left for tick labels (view units)"""

_COLORS = [
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127),
]  # fmt: skip


@dataclass(frozen=True)
class ParetoPoint:
    run_id: int
    method: str
    alpha: float | None
    step: int
    penalty: float
    reward: float

    @property
    def label(self) -> str:
        return self.method if self.alpha is None else f"{self.method} α={self.alpha:g}"


def _by_step(series: Series) -> dict[int, float]:
    """step → value; a repeated step (as after a resume) keeps its last value."""
    return dict(zip(series.steps.tolist(), series.values.tolist(), strict=True))


def pareto_points(store: Store, run_ids: Sequence[int]) -> list[ParetoPoint]:
    """Every evaluation (eval/penalty, eval/reward at one step) of the given runs."""
    points = []
    for run_id in run_ids:
        run = store.get_run(run_id)
        series = store.read_full(run_id, ["eval/penalty", "eval/reward"])
        if "eval/penalty" not in series or "eval/reward" not in series:
            continue
        penalty = _by_step(series["eval/penalty"])
        alpha = run.config.get("alpha")
        # one point per evaluation step (a repeated step, as after a resume, counts once)
        reward = _by_step(series["eval/reward"])
        for step in sorted(reward.keys() & penalty.keys()):
            points.append(ParetoPoint(
                run_id, run.method or "?", None if alpha is None else float(alpha),
                int(step), float(penalty[step]), float(reward[step]),
            ))  # fmt: skip
    return points


def nice_ticks(lo: float, hi: float, n: int = 5) -> np.ndarray:
    """About `n` round tick values covering [lo, hi]."""
    if not hi > lo:
        lo, hi = lo - 0.5, hi + 0.5
    raw = (hi - lo) / max(n - 1, 1)
    mag = 10 ** np.floor(np.log10(raw))
    step = min((m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw), default=10 * mag)
    return np.arange(np.floor(lo / step) * step, hi + step * 0.999, step)


class _Axes:
    """Maps data (penalty, reward) onto the canvas, y growing upwards."""

    def __init__(self, xs: np.ndarray, ys: np.ndarray) -> None:
        self.xt, self.yt = nice_ticks(xs.min(), xs.max()), nice_ticks(ys.min(), ys.max())

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        (x0, x1), (y0, y1) = self.xt[[0, -1]], self.yt[[0, -1]]
        u = MARGIN + (np.asarray(x) - x0) / (x1 - x0) * WIDTH
        v = MARGIN + HEIGHT - (np.asarray(y) - y0) / (y1 - y0) * HEIGHT
        return np.stack([u, v], -1)


def _log_axes(rec: rr.RecordingStream, ax: _Axes) -> None:
    origin = ax(ax.xt[:1], ax.yt[:1])[0]
    corner = (MARGIN + WIDTH, MARGIN)
    frame = [[(origin[0], corner[1]), tuple(origin), (corner[0], origin[1])]]
    rec.log("pareto/axes/frame", rr.LineStrips2D(frame, colors=[(200, 200, 200)]), static=True)
    xticks = ax(ax.xt, np.full(len(ax.xt), ax.yt[0]))
    yticks = ax(np.full(len(ax.yt), ax.xt[0]), ax.yt)
    ticks = [[p, p + (0, 8)] for p in xticks] + [[p, p - (8, 0)] for p in yticks]
    rec.log("pareto/axes/ticks", rr.LineStrips2D(ticks, colors=[(200, 200, 200)]), static=True)
    labels = [(xticks + (0, 24), ax.xt), (yticks - (40, 0), ax.yt)]
    for name, (pos, values) in zip(("x", "y"), labels, strict=True):
        rec.log(
            f"pareto/axes/{name}_labels",
            rr.Points2D(pos, radii=0.5, labels=[f"{v:.3g}" for v in values], show_labels=True),
            static=True,
        )
    titles = {
        "x_title": ((MARGIN + WIDTH / 2, MARGIN + HEIGHT + 55), "penalty per step →"),
        "y_title": ((MARGIN - 10, MARGIN - 25), "↑ reward per step"),
    }
    for name, (pos, text) in titles.items():
        rec.log(
            f"pareto/axes/{name}",
            rr.Points2D([pos], radii=0.5, labels=[text], show_labels=True),
            static=True,
        )


def _table(points: Sequence[ParetoPoint]) -> str:
    rows = ["| run | method | α | env step | penalty | reward |", "|---|---|---|---|---|---|"]
    for p in sorted(points, key=lambda p: (p.run_id, p.step)):
        alpha = "" if p.alpha is None else f"{p.alpha:g}"
        rows.append(
            f"| {p.run_id} | {p.method} | {alpha} | {p.step} | {p.penalty:.4g} | {p.reward:.4g} |"
        )
    return "\n".join(rows)


def pareto_blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin="/pareto", name="reward vs penalty"),
            rrb.TextDocumentView(origin="/table", name="points"),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="eval_step", expanded=True),
        collapse_panels=True,
    )


def write_pareto(path: str | Path, points: Sequence[ParetoPoint], recording_id: str) -> None:
    """Write the plot of `points` (at least one) to an .rrd file."""
    if not points:
        raise ValueError("points: a Pareto plot needs at least one evaluation")
    rec = rr.RecordingStream("anycost", recording_id=recording_id)
    rec.save(str(path), default_blueprint=pareto_blueprint())
    xs = np.array([p.penalty for p in points], np.float64)
    ys = np.array([p.reward for p in points], np.float64)
    ax = _Axes(xs, ys)
    _log_axes(rec, ax)
    rec.log("table", rr.TextDocument(_table(points), media_type="text/markdown"), static=True)
    labels = sorted({p.label for p in points})
    color = {label: _COLORS[i % len(_COLORS)] for i, label in enumerate(labels)}
    legend = np.array([[MARGIN + WIDTH - 160, MARGIN + 15 + 22 * i] for i in range(len(labels))])
    rec.log(
        "pareto/legend",
        rr.Points2D(legend, radii=6, colors=[color[lb] for lb in labels], labels=labels,
                    show_labels=True),
        static=True,
    )  # fmt: skip
    latest: dict[int, ParetoPoint] = {}
    for p in points:
        if p.run_id not in latest or p.step > latest[p.run_id].step:
            latest[p.run_id] = p
    # One entity per run: at each evaluation step, the run's points so far (a fuller front).
    for run_id in sorted(latest):
        mine = sorted((p for p in points if p.run_id == run_id), key=lambda p: p.step)
        for i, p in enumerate(mine):
            rec.set_time("eval_step", sequence=p.step)
            upto = mine[: i + 1]
            pos = ax(np.array([q.penalty for q in upto]), np.array([q.reward for q in upto]))
            radii = [4.0] * (len(upto) - 1) + [8.0]
            text = [f"{q.label} (run {q.run_id}, step {q.step})" for q in upto]
            rec.log(
                f"pareto/runs/{run_id}",
                rr.Points2D(pos, radii=radii, colors=[color[p.label]], labels=text),
            )
    rec.flush()
    rec.disconnect()
