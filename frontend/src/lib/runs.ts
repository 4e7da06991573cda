/**
 * Reading a run the way the tables show it: flattened config params, headline metrics from
 * the summary, duration and progress. Pure functions over API objects.
 */

import type { Run } from "../api/types";
import { finiteOrUndefined } from "./values";

/** Nested config flattened with "." (as the store flattens it into params). */
export function flattenConfig(
  config: Record<string, unknown>,
  prefix = "",
): Record<string, unknown> {
  const out: Record<string, unknown> = {};
  for (const [k, v] of Object.entries(config ?? {})) {
    const key = prefix ? `${prefix}.${k}` : k;
    if (v !== null && typeof v === "object" && !Array.isArray(v)) {
      Object.assign(out, flattenConfig(v as Record<string, unknown>, key));
    } else out[key] = v;
  }
  return out;
}

/** A param of a run: the run's own column first (task, method, seed), then its config. */
export function paramOf(run: Run, name: string): unknown {
  if (name === "task" || name === "method" || name === "seed" || name === "status") {
    return run[name] ?? flattenConfig(run.config)[name] ?? null;
  }
  const v = flattenConfig(run.config)[name];
  return v === undefined ? null : v;
}

/** Text for a param value (arrays as "[lo, hi]", missing as ""). */
export function paramText(v: unknown): string {
  if (v === null || v === undefined) return "";
  if (Array.isArray(v)) return `[${v.map(paramText).join(", ")}]`;
  return String(v);
}

/** Candidate summary keys for each headline column, the preferred one first. */
export const HEADLINE_KEYS: Record<string, readonly string[]> = {
  reward: ["eval/reward", "eval/reward_full", "eval/sampled/reward_full"],
  penalty: ["eval/penalty", "eval/penalty_full", "eval/sampled/penalty_full"],
  overshoot: ["eval/overshoot", "eval/sampled/overshoot"],
};

/** The first of `candidates` a run has in its summary. */
export function resolveKey(
  summary: Run["summary"],
  candidates: readonly string[],
): string | undefined {
  return candidates.find((k) => summary && k in summary);
}

/** Latest finite value of metric `key` (or of the first present of several candidates). */
export function latest(run: Run, key: string | readonly string[]): number | undefined {
  const k = typeof key === "string" ? key : resolveKey(run.summary, key);
  if (!k || !run.summary?.[k]) return undefined;
  return finiteOrUndefined(run.summary[k].latest);
}

/** Highest step any metric reached: the env steps done so far. */
export function latestStep(run: Run): number | undefined {
  // A list's summary may hold only the page's columns; the server then says the last step.
  if (run.last_step !== undefined && run.last_step !== null) return run.last_step;
  const steps = Object.values(run.summary ?? {}).map((s) => s.step);
  return steps.length ? Math.max(...steps) : undefined;
}

/** Fraction of config.steps done (0..1), when the config says how many steps the run takes. */
export function progress(run: Run): number | undefined {
  const total = Number(flattenConfig(run.config).steps);
  const done = latestStep(run);
  if (!(total > 0) || done === undefined) return run.status === "succeeded" ? 1 : undefined;
  return Math.min(done / total, 1);
}

/** Seconds from start to end (or to `now` while it runs). */
export function durationSeconds(run: Run, now: number = Date.now()): number | undefined {
  if (!run.started_at) return undefined;
  const start = Date.parse(run.started_at);
  const end = run.ended_at ? Date.parse(run.ended_at) : now;
  return Number.isFinite(start) && Number.isFinite(end)
    ? Math.max((end - start) / 1000, 0)
    : undefined;
}

/** Seconds left at the rate seen so far, for a running run with known progress. */
export function etaSeconds(run: Run, now: number = Date.now()): number | undefined {
  const p = progress(run);
  const d = durationSeconds(run, now);
  if (run.status !== "running" || p === undefined || d === undefined || p <= 0 || p >= 1)
    return undefined;
  return (d * (1 - p)) / p;
}

/** Every metric key present in any of the runs' summaries, sorted. */
export function summaryKeys(runs: readonly Run[]): string[] {
  const keys = new Set<string>();
  for (const r of runs) for (const k of Object.keys(r.summary ?? {})) keys.add(k);
  return [...keys].sort();
}

/** Config params whose value differs between runs (the ones worth a column or a group-by). */
export function varyingParams(runs: readonly Run[]): string[] {
  const values = new Map<string, Set<string>>();
  for (const r of runs) {
    for (const [k, v] of Object.entries(flattenConfig(r.config))) {
      if (!values.has(k)) values.set(k, new Set());
      values.get(k)!.add(paramText(v));
    }
  }
  return [...values.entries()]
    .filter(([, s]) => s.size > 1)
    .map(([k]) => k)
    .sort();
}

/** A label naming the group a run falls in when grouping by `params`. */
export function groupLabel(run: Run, params: readonly string[]): string {
  if (!params.length) return runLabel(run);
  return params.map((p) => `${p}=${paramText(paramOf(run, p)) || "–"}`).join(" ");
}

/** Short text naming a run in legends and tooltips. */
export function runLabel(run: Run): string {
  return (
    run.name || `#${run.id} ${run.method ?? ""}${run.seed != null ? ` s${run.seed}` : ""}`.trim()
  );
}

/** Compare two cell values for sorting: numbers numerically, missing values last. */
export function compareValues(a: unknown, b: unknown): number {
  const missing = (v: unknown) =>
    v === null || v === undefined || v === "" || (typeof v === "number" && !Number.isFinite(v));
  if (missing(a) || missing(b)) return missing(a) === missing(b) ? 0 : missing(a) ? 1 : -1;
  if (typeof a === "number" && typeof b === "number") return a - b;
  const na = Number(a);
  const nb = Number(b);
  if (Number.isFinite(na) && Number.isFinite(nb)) return na - nb;
  return String(a).localeCompare(String(b));
}

/** A run still queued or training: its trainer may write to it yet (not to delete). */
export function isTraining(run: Pick<Run, "status">): boolean {
  return run.status === "queued" || run.status === "running";
}
