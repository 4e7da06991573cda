/**
 * A run's metric curves held in the browser: loaded once over REST, then grown by the live
 * stream; turned into uPlot columns with EMA smoothing and the constraint bound. Also how the
 * Run view orders and groups its charts by metric prefix.
 */

import { ema } from "./ema";
import { appendPoints, decodeSeries, type Curve, type WireSeries } from "./values";

export type XAxis = "step" | "wall_time";

export class CurveSet {
  private curves = new Map<string, { step: Curve; wall_time: Curve }>();

  keys(): string[] {
    return [...this.curves.keys()];
  }

  has(key: string): boolean {
    return this.curves.has(key);
  }

  get(key: string, x: XAxis): Curve {
    return this.curves.get(key)?.[x] ?? { x: [], y: [] };
  }

  /** The earliest wall time of any point: the run's start for a relative time axis. */
  t0(): number {
    let t = Infinity;
    for (const c of this.curves.values())
      if (c.wall_time.x.length) t = Math.min(t, c.wall_time.x[0]);
    return Number.isFinite(t) ? t : 0;
  }

  /** The curve over steps, or over seconds since the run's first point. */
  along(key: string, x: XAxis): Curve {
    const c = this.get(key, x);
    if (x === "step") return c;
    const t0 = this.t0();
    return { x: c.x.map((t) => t - t0), y: c.y };
  }

  /** Points held for `key` (over steps). */
  count(key: string): number {
    return this.curves.get(key)?.step.x.length ?? 0;
  }

  /** Forget every curve (before a full refetch: points the store dropped must go too). */
  clear(): void {
    this.curves.clear();
  }

  /** Add points of every key in `series`; returns the keys that were new. */
  add(series: Record<string, WireSeries>): string[] {
    const fresh: string[] = [];
    for (const [key, s] of Object.entries(series)) {
      let c = this.curves.get(key);
      if (!c) {
        c = { step: { x: [], y: [] }, wall_time: { x: [], y: [] } };
        this.curves.set(key, c);
        fresh.push(key);
      }
      appendPoints(c.step, decodeSeries(s, "step"));
      appendPoints(c.wall_time, decodeSeries(s, "wall_time"));
    }
    return fresh;
  }
}

/** The curve without its points at x ≤ 0, which a log-scale x axis cannot place. */
export function positiveX(c: Curve, logX: boolean): Curve {
  if (!logX) return c;
  const keep = c.x.map((x) => x > 0);
  return { x: c.x.filter((_, i) => keep[i]), y: c.y.filter((_, i) => keep[i]) };
}

/** Whether the constraint bound belongs on this chart (per-step reward keys). */
export function isRewardKey(key: string): boolean {
  const last = key.split("/").pop() ?? "";
  return last.startsWith("reward");
}

/**
 * uPlot columns for one chart: [x, raw, smoothed] and, when given, a constant bound line.
 * On a log axis values ≤ 0 become gaps.
 */
export function chartColumns(
  c: Curve,
  weight: number,
  logY: boolean,
  bound?: number | null,
): [number[], ...(number | null)[][]] {
  const raw = logY ? c.y.map((v) => (v !== null && v > 0 ? v : null)) : c.y;
  const cols: [number[], ...(number | null)[][]] = [c.x, raw, ema(raw, weight)];
  if (bound !== null && bound !== undefined && Number.isFinite(bound))
    cols.push(c.x.map(() => bound));
  return cols;
}

const PREFIX_ORDER = [
  "eval",
  "lagrange",
  "diag",
  "critic",
  "mpo",
  "policy",
  "train",
  "env",
  "learner",
];
const HEADLINE_FIRST = ["eval/reward", "eval/penalty", "eval/overshoot"];

/** The section a key's chart goes in: everything before its last "/" ("other" when none). */
export function groupOf(key: string): string {
  const i = key.lastIndexOf("/");
  return i > 0 ? key.slice(0, i) : "other";
}

/** Keys grouped by prefix, sections and keys in reading order (eval first, headlines on top). */
export function groupKeys(keys: readonly string[]): { group: string; keys: string[] }[] {
  const groups = new Map<string, string[]>();
  for (const k of keys) {
    const g = groupOf(k);
    if (!groups.has(g)) groups.set(g, []);
    groups.get(g)!.push(k);
  }
  const rank = (g: string) => {
    const top = g.split("/")[0];
    const i = PREFIX_ORDER.indexOf(top);
    return (
      (i < 0 ? PREFIX_ORDER.length : i) * 1000 + (g.includes("z=") ? 500 : 0) + g.split("/").length
    );
  };
  const keyRank = (k: string) => {
    const i = HEADLINE_FIRST.indexOf(k);
    return i < 0 ? HEADLINE_FIRST.length : i;
  };
  return [...groups.entries()]
    .sort(([a], [b]) => rank(a) - rank(b) || a.localeCompare(b, undefined, { numeric: true }))
    .map(([group, ks]) => ({
      group,
      keys: ks.sort(
        (a, b) => keyRank(a) - keyRank(b) || a.localeCompare(b, undefined, { numeric: true }),
      ),
    }));
}
