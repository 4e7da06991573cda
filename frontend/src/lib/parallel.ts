/**
 * Parallel coordinates (Compare): one vertical axis per param that varies and per chosen metric
 * (its latest value), one polyline per run. A brush on an axis keeps the runs whose value lies
 * in its range; brushes on several axes all must hold. The drawing is charts/parallel.ts.
 */

import type { Run } from "../api/types";
import { latest, paramOf, paramText } from "./runs";

export interface Axis {
  id: string;
  label: string;
  kind: "num" | "cat";
  /** per run, in `runs` order: a number, a category's text, or null when the run has none */
  values: (number | string | null)[];
  /** num: [min, max] of the values; cat: the categories in axis order */
  domain: [number, number] | string[];
}

/** Axes for `runs`: the params that vary (numbers as numbers), then the metrics' latest values. */
export function buildAxes(
  runs: readonly Run[],
  params: readonly string[],
  metrics: readonly string[],
): Axis[] {
  const axes: Axis[] = [];
  for (const p of params) {
    const raw = runs.map((r) => paramOf(r, p));
    const numeric = raw.every((v) => v === null || typeof v === "number");
    const values = raw.map((v) => (v === null ? null : numeric ? (v as number) : paramText(v)));
    axes.push(axis(`param:${p}`, p, numeric ? "num" : "cat", values));
  }
  for (const k of metrics) {
    axes.push(
      axis(
        `metric:${k}`,
        k,
        "num",
        runs.map((r) => latest(r, k) ?? null),
      ),
    );
  }
  return axes.filter((a) => a.values.some((v) => v !== null));
}

function axis(
  id: string,
  label: string,
  kind: "num" | "cat",
  values: (number | string | null)[],
): Axis {
  if (kind === "cat") {
    const cats = [...new Set(values.filter((v): v is string => v !== null))].sort((a, b) =>
      a.localeCompare(b, undefined, { numeric: true }),
    );
    return { id, label, kind, values, domain: cats };
  }
  const nums = values.filter((v): v is number => typeof v === "number");
  const lo = Math.min(...nums);
  const hi = Math.max(...nums);
  return { id, label, kind, values, domain: [lo, hi] };
}

/** Position of a value on its axis, 0 (bottom) … 1 (top); null where the run has no value. */
export function position(a: Axis, v: number | string | null): number | null {
  if (v === null) return null;
  if (a.kind === "cat") {
    const cats = a.domain as string[];
    const i = cats.indexOf(String(v));
    return cats.length < 2 ? 0.5 : i / (cats.length - 1);
  }
  const [lo, hi] = a.domain as [number, number];
  return hi > lo ? ((v as number) - lo) / (hi - lo) : 0.5;
}

/** A brush: the band [lo, hi] of axis positions (0 … 1) it keeps. */
export type Brushes = Map<string, [number, number]>;

/** Indexes of the runs inside every brush (all of them when there is none). */
export function brushed(axes: readonly Axis[], brushes: Brushes, n: number): number[] {
  const keep: number[] = [];
  for (let i = 0; i < n; i++) {
    const ok = axes.every((a) => {
      const b = brushes.get(a.id);
      if (!b) return true;
      const p = position(a, a.values[i]);
      return p !== null && p >= b[0] - 1e-9 && p <= b[1] + 1e-9;
    });
    if (ok) keep.push(i);
  }
  return keep;
}
