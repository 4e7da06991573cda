/**
 * Time-series charts on uPlot: columnar data ([xs, ys1, ys2 …]), gaps for non-finite values,
 * optional log y, and a ChartGroup that syncs cursors and zoom across the charts of one view
 * (drag to zoom any chart: all follow; double-click: all reset).
 */

import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import { fmtDuration, fmtElapsedTicks, fmtNum, fmtTicks } from "../lib/format";
import { chartTheme, withAlpha } from "./theme";

export interface LineSpec {
  label: string;
  color: string;
  width?: number;
  /** drawn faint, behind (the raw curve under its EMA) */
  faint?: boolean;
  dash?: number[];
  /** kept out of the legend (band edges) */
  legend?: boolean;
}

/** Fill between two series (1-based uPlot indexes): the ± std band. */
export interface BandSpec {
  upper: number;
  lower: number;
  color: string;
}

export interface ChartSpec {
  title: string;
  /** x is wall time: seconds since the run's first point */
  xTime: boolean;
  logY: boolean;
  /** log-scale x (points at x ≤ 0 must already be left out) */
  logX?: boolean;
  /** x is this metric's value, not steps or time */
  xLabel?: string;
  /** join across gaps: lines whose points fall between other lines' x values (metric x) */
  spanGaps?: boolean;
  height?: number;
  lines: LineSpec[];
  bands?: BandSpec[];
}

export type Columns = [number[], ...(number | null)[][]];

let groupSeq = 0;

/** Charts that share a cursor and an x zoom. */
export class ChartGroup {
  readonly key = `g${++groupSeq}`;
  readonly charts = new Set<uPlot>();
  /** set while the user has zoomed in, so live updates keep the zoom */
  zoomed = false;
  private ro = new ResizeObserver((entries) => {
    for (const e of entries) {
      const u = this.byEl.get(e.target);
      if (u) u.setSize({ width: Math.max(e.contentRect.width, 200), height: u.height });
    }
  });
  private byEl = new Map<Element, uPlot>();

  /** A new chart in `el` (which sets its width). */
  add(el: HTMLElement, spec: ChartSpec, data: Columns): uPlot {
    const t = chartTheme();
    const axis = {
      stroke: t.axis,
      grid: { stroke: t.grid, width: 1 },
      ticks: { stroke: t.grid, width: 1 },
      font: t.font,
    };
    const series: uPlot.Series[] = [
      {
        label: spec.xLabel ?? (spec.xTime ? "elapsed" : "step"),
        value: (_u, v) =>
          v == null ? "–" : spec.xTime ? fmtDuration(v) : spec.xLabel ? fmtNum(v) : String(v),
      },
      ...spec.lines.map((l) => ({
        label: l.label,
        stroke: l.faint ? withAlpha(l.color, 0.25) : l.color,
        width: l.width ?? (l.faint ? 1 : 1.75),
        dash: l.dash,
        spanGaps: spec.spanGaps ?? false,
        // A key set to undefined would replace uPlot's default (dots while the points are
        // sparse) with "never": a run with one evaluation then showed an empty chart.
        points: l.faint ? { show: false } : { size: 4 },
        value: (_u: uPlot, v: number | null) => fmtNum(v),
      })),
    ];
    const opts: uPlot.Options = {
      title: spec.title,
      width: Math.max(el.clientWidth, 200),
      height: spec.height ?? 190,
      series,
      bands: spec.bands?.map((b) => ({
        series: [b.upper, b.lower] as [number, number],
        fill: withAlpha(b.color, 0.18),
      })),
      scales: {
        x: spec.logX ? { time: false, distr: 3, log: 10 } : { time: false },
        y: spec.logY ? { distr: 3, log: 10 } : { auto: true },
      },
      axes: [
        {
          ...axis,
          label: spec.xLabel,
          values: (_u, vals) => (spec.xTime ? fmtElapsedTicks(vals) : fmtTicks(vals)),
        },
        { ...axis, size: 52, values: (_u, vals) => fmtTicks(vals) },
      ],
      legend: { live: true },
      cursor: {
        sync: { key: this.key, setSeries: false },
        drag: { x: true, y: false, setScale: false },
      },
      hooks: {
        setSelect: [(u) => this.onSelect(u)],
        draw: [(u) => reportDrawn(spec.title, u)],
      },
    };
    const u = new uPlot(opts, data as uPlot.AlignedData, el);
    spec.lines.forEach((l, i) => {
      if (l.legend === false) {
        const row = u.root.querySelectorAll(".u-legend .u-series")[i + 1] as
          HTMLElement | undefined;
        if (row) row.style.display = "none";
      }
    });
    u.over.addEventListener("dblclick", () => this.resetZoom());
    // Handle for the browser tests (zoom sync is checked on the charts' scales).
    (el as HTMLElement & { uplot?: uPlot }).uplot = u;
    this.charts.add(u);
    this.byEl.set(el, u);
    this.ro.observe(el);
    return u;
  }

  /** New data for a chart; keeps the user's zoom while zoomed. */
  update(u: uPlot, data: Columns): void {
    u.setData(data as uPlot.AlignedData, !this.zoomed);
  }

  remove(u: uPlot): void {
    this.charts.delete(u);
    for (const [el, c] of this.byEl)
      if (c === u) {
        this.ro.unobserve(el);
        this.byEl.delete(el);
      }
    u.destroy();
  }

  destroy(): void {
    this.ro.disconnect();
    for (const u of this.charts) u.destroy();
    this.charts.clear();
    this.byEl.clear();
  }

  private onSelect(u: uPlot): void {
    if (u.select.width < 2) return;
    const min = u.posToVal(u.select.left, "x");
    const max = u.posToVal(u.select.left + u.select.width, "x");
    u.setSelect({ left: 0, top: 0, width: 0, height: 0 }, false);
    this.zoomed = true;
    for (const c of this.charts) c.setScale("x", { min, max });
  }

  resetZoom(): void {
    this.zoomed = false;
    for (const c of this.charts) c.setData(c.data, true);
  }
}

/**
 * Timing hook for bench/dashboard.py and the browser tests: after a chart draws, a page that
 * defines `window.__anycostDrawn(title, lastStep, points)` is told the newest x it shows.
 */
function reportDrawn(title: string, u: uPlot): void {
  const hook = (
    window as { __anycostDrawn?: (title: string, lastX: number | null, points: number) => void }
  ).__anycostDrawn;
  if (!hook) return;
  const xs = u.data[0];
  hook(title, xs.length ? (xs[xs.length - 1] as number) : null, xs.length);
}

/** Drop values a log axis cannot show (≤ 0) as gaps. */
export function forLog(y: (number | null)[], logY: boolean): (number | null)[] {
  return logY ? y.map((v) => (v !== null && v > 0 ? v : null)) : y;
}
