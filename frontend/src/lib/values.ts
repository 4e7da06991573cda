/**
 * Metric values as the API sends them, and as charts draw them.
 *
 * JSON has no NaN or infinities, so the store writes them as the strings "nan", "inf" and
 * "-inf". Charts draw every non-finite value as a gap (null for uPlot), never as a spike.
 */

export type WireValue = number | string | null | undefined;

/** A wire value as a JS number: "nan"/"inf"/"-inf" become NaN/±Infinity, null becomes NaN. */
export function decodeValue(v: WireValue): number {
  if (typeof v === "number") return v;
  if (v === null || v === undefined) return NaN;
  switch (v.trim().toLowerCase()) {
    case "inf":
    case "+inf":
    case "infinity":
      return Infinity;
    case "-inf":
    case "-infinity":
      return -Infinity;
    case "nan":
      return NaN;
    default: {
      const n = Number(v);
      return v.trim() === "" ? NaN : n;
    }
  }
}

/** The value a chart draws: a finite number, or null for a gap. */
export function plotValue(v: WireValue): number | null {
  const n = decodeValue(v);
  return Number.isFinite(n) ? n : null;
}

/** A finite number or undefined (for table cells and averages, where gaps are skipped). */
export function finiteOrUndefined(v: WireValue): number | undefined {
  const n = decodeValue(v);
  return Number.isFinite(n) ? n : undefined;
}

/** A metric series ready to draw: x (step or unix seconds) and y with gaps as null. */
export interface Curve {
  x: number[];
  y: (number | null)[];
}

export interface WireSeries {
  step: number[];
  value: WireValue[];
  wall_time?: number[] | null;
}

/** A wire series as a curve over env steps or wall time (points without a wall time dropped). */
export function decodeSeries(s: WireSeries, x: "step" | "wall_time" = "step"): Curve {
  const out: Curve = { x: [], y: [] };
  const xs = x === "step" ? s.step : (s.wall_time ?? []);
  const n = Math.min(xs.length, s.value.length);
  for (let i = 0; i < n; i++) {
    const xi = xs[i];
    if (typeof xi !== "number" || !Number.isFinite(xi)) continue;
    out.x.push(xi);
    out.y.push(plotValue(s.value[i]));
  }
  return out;
}

/**
 * Merge new points into a curve kept sorted by x (uPlot needs ascending x). Live points almost
 * always come after the last one, so that case is a plain push; a point at an x already
 * present replaces it (a re-logged step).
 */
export function appendPoints(curve: Curve, add: Curve): Curve {
  for (let i = 0; i < add.x.length; i++) {
    const x = add.x[i];
    const y = add.y[i];
    const last = curve.x.length ? curve.x[curve.x.length - 1] : -Infinity;
    if (x > last) {
      curve.x.push(x);
      curve.y.push(y);
      continue;
    }
    let lo = 0;
    let hi = curve.x.length;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (curve.x[mid] < x) lo = mid + 1;
      else hi = mid;
    }
    if (curve.x[lo] === x) curve.y[lo] = y;
    else {
      curve.x.splice(lo, 0, x);
      curve.y.splice(lo, 0, y);
    }
  }
  return curve;
}
