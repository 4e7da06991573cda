/**
 * What sets compared runs apart: the config params whose values are not the same in every run
 * (MLflow's "show diff only"). Pure; the Compare view draws it as a table, runs as columns.
 */

import type { Run } from "../api/types";
import { flattenConfig, paramText } from "./runs";

export interface ParamsDiff {
  /** params that differ, sorted; each row holds one text per run (same order as `runs`) */
  rows: { key: string; values: string[]; differsFromFirst: boolean[] }[];
  /** params every run has with the same value */
  same: number;
}

export function paramsDiff(runs: readonly Run[]): ParamsDiff {
  const flat = runs.map((r) => ({
    task: r.task,
    method: r.method,
    seed: r.seed,
    ...flattenConfig(r.config ?? {}),
  }));
  const keys = [...new Set(flat.flatMap((f) => Object.keys(f)))].sort();
  const rows: ParamsDiff["rows"] = [];
  let same = 0;
  for (const key of keys) {
    const values = flat.map((f) => paramText((f as Record<string, unknown>)[key]));
    if (values.every((v) => v === values[0])) {
      same += 1;
      continue;
    }
    rows.push({ key, values, differsFromFirst: values.map((v) => v !== values[0]) });
  }
  return { rows, same };
}
