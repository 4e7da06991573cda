/**
 * The Pareto scatter on uPlot: one points-only series per group (method, α), the frontier as a
 * line through its points, and a hover card plus click on the nearest point (uPlot's cursor
 * snaps to x only, so picking is done here in pixel space).
 */

import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import { fmtNum, fmtTicks } from "../lib/format";
import { chartTheme } from "./theme";

export interface ScatterPoint {
  x: number;
  y: number;
  group: number;
  id: number;
}

export interface ScatterSpec {
  points: ScatterPoint[];
  groups: { label: string; color: string }[];
  /** indexes into `points`, ordered by x */
  frontier: number[];
  xLabel: string;
  yLabel: string;
  logX: boolean;
  height?: number;
  hover: (p: ScatterPoint | null, left: number, top: number) => void;
  click: (p: ScatterPoint) => void;
}

export function scatterChart(el: HTMLElement, spec: ScatterSpec): uPlot {
  const t = chartTheme();
  const axis = {
    stroke: t.axis,
    grid: { stroke: t.grid, width: 1 },
    ticks: { stroke: t.grid, width: 1 },
    font: t.font,
  };
  const pts = spec.points.filter(
    (p) => Number.isFinite(p.x) && Number.isFinite(p.y) && (!spec.logX || p.x > 0),
  );
  const xs = [...new Set(pts.map((p) => p.x))].sort((a, b) => a - b);
  const at = new Map(xs.map((x, i) => [x, i]));
  const cols: (number | null)[][] = spec.groups.map(() => new Array(xs.length).fill(null));
  for (const p of pts) cols[p.group][at.get(p.x)!] = p.y;
  const front: (number | null)[] = new Array(xs.length).fill(null);
  for (const i of spec.frontier) {
    const p = spec.points[i];
    if (at.has(p.x)) front[at.get(p.x)!] = p.y;
  }
  const u = new uPlot(
    {
      width: Math.max(el.clientWidth, 300),
      height: spec.height ?? 420,
      series: [
        { label: spec.xLabel, value: (_u, v) => fmtNum(v) },
        ...spec.groups.map((g) => ({
          label: g.label,
          stroke: g.color,
          fill: g.color,
          paths: () => null,
          points: { show: true, size: 9, fill: g.color, stroke: g.color },
          value: (_u: uPlot, v: number | null) => fmtNum(v),
        })),
        {
          label: "frontier",
          stroke: t.axis,
          width: 1.5,
          dash: [6, 4],
          spanGaps: true,
          points: { show: false },
          value: (_u: uPlot, v: number | null) => fmtNum(v),
        },
      ],
      scales: {
        x: { time: false, ...(spec.logX ? { distr: 3, log: 10 } : {}) },
        y: { auto: true },
      },
      axes: [
        { ...axis, label: spec.xLabel, values: (_u, v) => fmtTicks(v) },
        { ...axis, label: spec.yLabel, size: 60, values: (_u, v) => fmtTicks(v) },
      ],
      cursor: { x: false, y: false, points: { show: false }, drag: { x: false, y: false } },
      legend: { live: false },
    },
    [xs, ...cols, front] as uPlot.AlignedData,
    el,
  );
  const nearest = (e: MouseEvent): ScatterPoint | null => {
    const r = u.over.getBoundingClientRect();
    const mx = e.clientX - r.left;
    const my = e.clientY - r.top;
    let best: ScatterPoint | null = null;
    let bestD = 14 * 14;
    for (const p of pts) {
      const dx = u.valToPos(p.x, "x") - mx;
      const dy = u.valToPos(p.y, "y") - my;
      const d = dx * dx + dy * dy;
      if (d < bestD) {
        bestD = d;
        best = p;
      }
    }
    return best;
  };
  u.over.addEventListener("mousemove", (e) => {
    const p = nearest(e);
    u.over.style.cursor = p ? "pointer" : "default";
    if (!p) return spec.hover(null, 0, 0);
    spec.hover(
      p,
      u.valToPos(p.x, "x") + u.over.offsetLeft,
      u.valToPos(p.y, "y") + u.over.offsetTop,
    );
  });
  u.over.addEventListener("mouseleave", () => spec.hover(null, 0, 0));
  u.over.addEventListener("click", (e) => {
    const p = nearest(e);
    if (p) spec.click(p);
  });
  return u;
}
