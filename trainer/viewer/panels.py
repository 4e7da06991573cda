"""GUI building blocks shared by the replay and live viewers: uPlot charts and raster panels.

A chart's cursor at the current step is a spike series on its own fixed 0–1 scale (NaN gaps,
uPlot's usual device, make viser's chart draw nothing at all). The λ heatmap
(``trainer.scene.heatmap``) and the Pareto panel are small RGB images drawn with numpy (viser's
``add_image``), so they redraw cheaply many times a second; here are their markers and axes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import viser
from viser import uplot

CURSOR = "#d62728"


def draw_marker(img: np.ndarray, row: int, col: int, color=(255, 40, 40), r: int = 4) -> None:
    """A cross centred at (row, col), clipped to the image; in place."""
    h, w = img.shape[:2]
    if not (0 <= row < h and 0 <= col < w):
        return
    img[max(row - r, 0) : row + r + 1, col] = color
    img[row, max(col - r, 0) : col + r + 1] = color


def to_pixel(
    value: float, lo: float, hi: float, size: int, flip: bool = False, clamp: bool = False
) -> int:
    """Pixel index of ``value`` on an axis [lo, hi] drawn over ``size`` pixels; -1 outside
    (or the nearest edge with ``clamp``)."""
    if not np.isfinite(value):
        return -1
    if clamp:
        value = min(max(value, lo), hi)
    elif not lo <= value <= hi:
        return -1
    p = int((value - lo) / max(hi - lo, 1e-12) * (size - 1) + 0.5)
    return size - 1 - p if flip else p


def series_chart(
    gui: viser.GuiApi, title: str, x: np.ndarray, ys: Sequence[np.ndarray],
    labels: Sequence[str], colors: Sequence[str], x_label: str, cursor_at: int | None = None,
) -> viser.GuiUplotHandle:  # fmt: skip
    """A small uPlot chart with a numeric x axis (not dates) and one series per ``ys``; with
    ``cursor_at``, one more series: a vertical cursor at that index (``cursor_series``)."""
    series = [uplot.Series(label=x_label)]
    series += [
        uplot.Series(label=label, stroke=color, width=1.5)
        for label, color in zip(labels, colors, strict=True)
    ]
    data = [np.asarray(x, np.float64), *(np.asarray(y, np.float64) for y in ys)]
    scales = {"x": uplot.Scale(time=False)}
    if cursor_at is not None:
        series.append(uplot.Series(label="now", stroke=CURSOR, width=2, scale="cursor"))
        data.append(cursor_series(len(x), cursor_at))
        # 0 sits just below the plot (clipped), 1 at its top: only the spike shows.
        scales["cursor"] = uplot.Scale(auto=False, range=(0.25, 1.0))
    return gui.add_uplot(
        data=tuple(data), series=tuple(series), title=title, scales=scales, aspect=2.0
    )


def cursor_series(n: int, index: int) -> np.ndarray:
    """0 everywhere, 1 at ``index``: on the chart's own 0–1 "cursor" scale a vertical line at
    the current step. (NaN gaps would be the usual way, but viser's uPlot then draws nothing.)"""
    out = np.zeros(n)
    if 0 <= index < n:
        out[index] = 1.0
    return out
