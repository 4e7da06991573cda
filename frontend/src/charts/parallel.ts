/**
 * Parallel coordinates in SVG (lib/parallel.ts holds the axes and the brush logic): one axis per
 * param or metric, one polyline per run in its group's colour. Drag along an axis to brush a
 * range (the runs outside every brush fade and `changed` gets the runs kept); click an axis
 * without dragging to clear its brush.
 */

import { fmtNum } from "../lib/format";
import { brushed, position, type Axis, type Brushes } from "../lib/parallel";
import { chartTheme } from "./theme";

const NS = "http://www.w3.org/2000/svg";
const PAD = { top: 28, bottom: 26, side: 56 };

function svg<K extends keyof SVGElementTagNameMap>(
  tag: K,
  attrs: Record<string, string | number>,
  parent?: Element,
): SVGElementTagNameMap[K] {
  const el = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, String(v));
  parent?.append(el);
  return el;
}

function tickText(a: Axis, at: "lo" | "hi"): string {
  if (a.kind === "cat") return "";
  const [lo, hi] = a.domain as [number, number];
  return fmtNum(at === "lo" ? lo : hi);
}

export interface ParallelSpec {
  axes: Axis[];
  /** per run: its colour and a label for the hover title */
  lines: { color: string; label: string }[];
  brushes: Brushes;
  changed: (kept: number[]) => void;
  height?: number;
}

export function parallelChart(el: HTMLElement, spec: ParallelSpec): SVGSVGElement {
  const t = chartTheme();
  const width = Math.max(el.clientWidth, 320);
  const height = spec.height ?? 260;
  const root = svg("svg", { width, height, class: "parallel", role: "img" });
  const n = spec.lines.length;
  const step = spec.axes.length > 1 ? (width - 2 * PAD.side) / (spec.axes.length - 1) : 0;
  const xOf = (i: number) => (spec.axes.length > 1 ? PAD.side + i * step : width / 2);
  const inner = height - PAD.top - PAD.bottom;
  const yOf = (p: number) => PAD.top + (1 - p) * inner;

  const paths = spec.lines.map((line, r) => {
    let d = "";
    let pen = false;
    spec.axes.forEach((a, i) => {
      const p = position(a, a.values[r]);
      if (p === null) {
        pen = false;
        return;
      }
      d += `${pen ? "L" : "M"}${xOf(i).toFixed(1)},${yOf(p).toFixed(1)}`;
      pen = true;
    });
    const path = svg("path", { d, fill: "none", stroke: line.color, "stroke-width": 1.6,
                               "data-run": r }, root); // prettier-ignore
    svg("title", {}, path).textContent = line.label;
    return path;
  });

  const restyle = () => {
    const kept = new Set(brushed(spec.axes, spec.brushes, n));
    paths.forEach((p, r) => {
      p.setAttribute("stroke-opacity", kept.has(r) ? "0.9" : "0.12");
      p.classList.toggle("kept", kept.has(r));
    });
    return [...kept].sort((a, b) => a - b);
  };

  spec.axes.forEach((a, i) => {
    const x = xOf(i);
    const g = svg("g", { class: "pc-axis", "data-axis": a.id }, root);
    svg("line", { x1: x, x2: x, y1: PAD.top, y2: PAD.top + inner, stroke: t.axis }, g);
    const label = svg(
      "text",
      { x, y: 14, "text-anchor": "middle", fill: t.axis, "font-size": 11 },
      g,
    );
    label.textContent = a.label.length > 24 ? `…${a.label.slice(-23)}` : a.label;
    svg("title", {}, label).textContent = a.label;
    const tick = (text: string, y: number) => {
      const tx = svg("text", { x: x + 4, y, fill: t.axis, "font-size": 10 }, g);
      tx.textContent = text;
    };
    if (a.kind === "num") {
      tick(tickText(a, "hi"), PAD.top + 4);
      tick(tickText(a, "lo"), PAD.top + inner);
    } else {
      (a.domain as string[]).forEach((c, ci, all) =>
        tick(c, yOf(all.length < 2 ? 0.5 : ci / (all.length - 1)) + 4),
      );
    }
    const brushRect = svg("rect", { x: x - 8, width: 16, y: 0, height: 0, fill: t.axis,
                                    "fill-opacity": 0.18, class: "pc-brush" }, g); // prettier-ignore
    const show = () => {
      const b = spec.brushes.get(a.id);
      brushRect.setAttribute("y", String(b ? yOf(b[1]) : 0));
      brushRect.setAttribute("height", String(b ? yOf(b[0]) - yOf(b[1]) : 0));
    };
    show();
    // The hit area: a band around the axis where a drag draws the brush.
    const hit = svg("rect", { x: x - 12, width: 24, y: PAD.top - 4, height: inner + 8,
                              fill: "transparent", class: "pc-hit", "data-axis": a.id,
                              style: "cursor: ns-resize" }, g); // prettier-ignore
    hit.addEventListener("pointerdown", (e) => {
      const top = root.getBoundingClientRect().top;
      const p0 = 1 - (e.clientY - top - PAD.top) / inner;
      let moved = false;
      hit.setPointerCapture(e.pointerId);
      const move = (ev: PointerEvent) => {
        const p1 = 1 - (ev.clientY - top - PAD.top) / inner;
        if (Math.abs(p1 - p0) * inner < 3) return;
        moved = true;
        const lo = Math.max(0, Math.min(p0, p1));
        const hi = Math.min(1, Math.max(p0, p1));
        spec.brushes.set(a.id, [lo, hi]);
        show();
        restyle();
      };
      const up = () => {
        hit.removeEventListener("pointermove", move);
        hit.removeEventListener("pointerup", up);
        if (!moved) spec.brushes.delete(a.id);
        show();
        spec.changed(restyle());
      };
      hit.addEventListener("pointermove", move);
      hit.addEventListener("pointerup", up);
    });
  });
  restyle();
  el.replaceChildren(root);
  return root;
}
