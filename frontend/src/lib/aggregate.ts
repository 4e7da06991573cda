/**
 * Seed aggregation: the mean ± std band of one metric across runs that differ only by seed.
 *
 * Runs rarely log at identical steps, so every curve is read at a common x: the union of their
 * x values (or an even grid when that union is large), each curve linearly interpolated between
 * its own neighbouring finite points and only inside its own x range — a run that stopped
 * early no longer counts towards the mean past its last point.
 */

import type { Curve } from "./values";

export interface Band {
  x: number[];
  mean: (number | null)[];
  std: (number | null)[];
  lo: (number | null)[];
  hi: (number | null)[];
  /** how many curves cover each x */
  n: number[];
}

/** y of `c` at `x` by linear interpolation; null outside its range or next to a gap. */
export function interpolate(c: Curve, x: number): number | null {
  const xs = c.x;
  if (!xs.length || x < xs[0] || x > xs[xs.length - 1]) return null;
  let lo = 0;
  let hi = xs.length - 1;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (xs[mid] < x) lo = mid + 1;
    else hi = mid;
  }
  if (xs[lo] === x) return c.y[lo];
  const y0 = c.y[lo - 1];
  const y1 = c.y[lo];
  if (y0 === null || y1 === null) return null;
  const t = (x - xs[lo - 1]) / (xs[lo] - xs[lo - 1]);
  return y0 + t * (y1 - y0);
}

/** The common x: the sorted union of the curves' x, or `maxPoints` even steps across it. */
export function commonX(curves: readonly Curve[], maxPoints = 1000): number[] {
  const all = new Set<number>();
  for (const c of curves) for (const x of c.x) all.add(x);
  const xs = [...all].sort((a, b) => a - b);
  if (xs.length <= maxPoints) return xs;
  const lo = xs[0];
  const hi = xs[xs.length - 1];
  return Array.from({ length: maxPoints }, (_, i) => lo + ((hi - lo) * i) / (maxPoints - 1));
}

/** Mean and (population) standard deviation across curves at each common x. */
export function aggregateSeeds(curves: readonly Curve[], maxPoints = 1000): Band {
  const x = commonX(curves, maxPoints);
  const band: Band = { x, mean: [], std: [], lo: [], hi: [], n: [] };
  for (const xi of x) {
    let sum = 0;
    let sq = 0;
    let n = 0;
    for (const c of curves) {
      const v = interpolate(c, xi);
      if (v === null) continue;
      sum += v;
      sq += v * v;
      n++;
    }
    band.n.push(n);
    if (n === 0) {
      band.mean.push(null);
      band.std.push(null);
      band.lo.push(null);
      band.hi.push(null);
      continue;
    }
    const mean = sum / n;
    const std = Math.sqrt(Math.max(sq / n - mean * mean, 0));
    band.mean.push(mean);
    band.std.push(std);
    band.lo.push(mean - std);
    band.hi.push(mean + std);
  }
  return band;
}

/** Mean and population std of plain numbers (undefined ones skipped). */
export function meanStd(values: readonly (number | undefined)[]): {
  mean: number;
  std: number;
  n: number;
} {
  const v = values.filter((x): x is number => x !== undefined && Number.isFinite(x));
  if (!v.length) return { mean: NaN, std: NaN, n: 0 };
  const mean = v.reduce((a, b) => a + b, 0) / v.length;
  const variance = v.reduce((a, b) => a + (b - mean) * (b - mean), 0) / v.length;
  return { mean, std: Math.sqrt(variance), n: v.length };
}

/** What a seed band shows around the mean: ± the std across seeds, ± the standard error of
 * the mean, or its 95 % confidence interval (Student's t, as RL papers report few seeds). */
export type BandKind = "std" | "sem" | "ci95";
export const BAND_KINDS: Record<BandKind, string> = {
  std: "± std",
  sem: "± standard error",
  ci95: "95 % CI",
};

// t_{0.975, df} for df = 1 … 30; past 30, the normal's 1.96 is within 4 %.
const T975 = [
  12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.16, 2.145,
  2.131, 2.12, 2.11, 2.101, 2.093, 2.086, 2.08, 2.074, 2.069, 2.064, 2.06, 2.056, 2.052, 2.048,
  2.045, 2.042,
];

/** Half-width of the band at each x of `band` (null where fewer than two curves cover it,
 * except for `std`, which is 0 for one curve: a single seed has no spread to show). */
export function bandHalfWidth(band: Band, kind: BandKind): (number | null)[] {
  return band.std.map((sd, i) => {
    const n = band.n[i];
    if (sd === null) return null;
    if (kind === "std") return sd;
    if (n < 2) return null;
    const sem = (sd * Math.sqrt(n / (n - 1))) / Math.sqrt(n); // sample std / √n
    return kind === "sem" ? sem : sem * (T975[n - 2] ?? 1.96);
  });
}
