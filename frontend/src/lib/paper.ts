/**
 * The paper's own numbers (Bohez et al., Tables I–III), shown beside the user's results. They
 * live in results/paper.json, which results/ reads too, so the dashboard and the reproduction
 * scripts quote one copy; Vite inlines it at build time. Each entry is [reward or velocity
 * overshoot, penalty].
 */

import paper from "../../../results/paper.json";

export type Pair = readonly [number, number];
type Rows = Record<string, Record<string, Pair>>;

/** `rows` with every entry checked to be a pair (JSON's arrays type as number[] of any length). */
function pairs(rows: Record<string, Record<string, number[]>>): Rows {
  const out: Rows = {};
  for (const [row, cols] of Object.entries(rows)) {
    out[row] = {};
    for (const [col, v] of Object.entries(cols)) {
      if (v.length !== 2) throw new Error(`results/paper.json: ${row} / ${col} is not a pair`);
      out[row][col] = [v[0], v[1]];
    }
  }
  return out;
}

/** Table I: task → window → method → [reward, penalty] (per-step averages). */
export const PAPER_TABLE1: Record<string, Rows> = Object.fromEntries(
  Object.entries(paper.table1.rows).map(([task, windows]) => [task, pairs(windows)]),
);

/** Table II: target velocity → column (alpha=… or constrained) → [overshoot m/s, penalty W]. */
export const PAPER_TABLE2 = pairs(paper.table2.rows);

/** Table III: evaluated target of a conditional policy → column → [overshoot, penalty]. */
export const PAPER_TABLE3 = pairs(paper.table3.rows);
