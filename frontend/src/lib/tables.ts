/**
 * The paper's comparison tables computed from the user's finished runs: runs are pivoted into
 * (row, column) cells, each metric averaged over the runs (seeds) in the cell, and the best
 * cell of each row picked the way the paper highlights it.
 */

import type { Run } from "../api/types";
import { meanStd } from "./aggregate";
import { PAPER_TABLE1, PAPER_TABLE2, PAPER_TABLE3, type Pair } from "./paper";
import { flattenConfig, latest, paramText } from "./runs";

export interface Stat {
  mean: number;
  std: number;
  n: number;
}

export interface Cell {
  stats: Record<string, Stat>;
  runIds: number[];
  paper?: Pair;
}

export interface TableRow {
  label: string;
  /** secondary label (Table I: the window) */
  sub?: string;
  cells: Record<string, Cell>;
  /** the column of the highlighted cell */
  best?: string;
}

export interface Table {
  columns: { id: string; label: string }[];
  /** metric names in each cell, e.g. ["reward", "penalty"] */
  metrics: string[];
  rows: TableRow[];
}

/** One run's contribution to a row: its metric values there. */
export interface Contribution {
  row: string;
  values: Record<string, number | undefined>;
}

/**
 * Average metric values over the runs in each (row, column) cell. `contributions(run)` says
 * which rows a run reports (a conditional run reports one per evaluated target) and `column(run)`
 * its column, or undefined to leave the run out.
 */
export function pivotAverage(
  runs: readonly Run[],
  contributions: (run: Run) => Contribution[],
  column: (run: Run) => string | undefined,
): Map<string, Map<string, Cell>> {
  const raw = new Map<
    string,
    Map<string, { values: Record<string, (number | undefined)[]>; runIds: number[] }>
  >();
  for (const run of runs) {
    const col = column(run);
    if (col === undefined) continue;
    for (const { row, values } of contributions(run)) {
      if (!raw.has(row)) raw.set(row, new Map());
      const cols = raw.get(row)!;
      if (!cols.has(col)) cols.set(col, { values: {}, runIds: [] });
      const cell = cols.get(col)!;
      cell.runIds.push(run.id);
      for (const [k, v] of Object.entries(values)) (cell.values[k] ??= []).push(v);
    }
  }
  const out = new Map<string, Map<string, Cell>>();
  for (const [row, cols] of raw) {
    const m = new Map<string, Cell>();
    for (const [col, cell] of cols) {
      const stats: Record<string, Stat> = {};
      for (const [k, vs] of Object.entries(cell.values)) stats[k] = meanStd(vs);
      m.set(col, { stats, runIds: cell.runIds });
    }
    out.set(row, m);
  }
  return out;
}

/** The column whose `metric` is smallest (or smallest in absolute value) among `among`. */
export function bestColumn(
  cells: Record<string, Cell>,
  metric: string,
  mode: "min" | "max" | "minAbs",
  among?: readonly string[],
): string | undefined {
  let best: string | undefined;
  let bestScore = Infinity;
  for (const [col, cell] of Object.entries(cells)) {
    if (among && !among.includes(col)) continue;
    const v = cell.stats[metric]?.mean;
    if (v === undefined || !Number.isFinite(v) || !cell.stats[metric].n) continue;
    const score = mode === "min" ? v : mode === "max" ? -v : Math.abs(v);
    if (score < bestScore) {
      bestScore = score;
      best = col;
    }
  }
  return best;
}

function evalKey(metric: string, z?: string): string[] {
  const inner = z === undefined ? metric : `z=${z}/${metric}`;
  return [`eval/sampled/${inner}`, `eval/${inner}`];
}

// -- Table I -------------------------------------------------------------------------------------

export const TABLE1_TASKS = ["cartpole-swingup", "humanoid-stand", "humanoid-walk"] as const;
export const TABLE1_METHODS = ["constrained", "unconstrained", "original"] as const;
export const WINDOWS = [
  { id: "full", label: "full" },
  { id: "last_half", label: "last half" },
] as const;

/** Table I: reward / penalty per task and window for the three training setups. */
export function buildTable1(runs: readonly Run[]): Table {
  const pivot = pivotAverage(
    runs.filter((r) => (TABLE1_TASKS as readonly string[]).includes(r.task ?? "")),
    (run) =>
      WINDOWS.map((w) => ({
        row: `${run.task}|${w.id}`,
        values: {
          reward: latest(run, evalKey(`reward_${w.id}`)),
          penalty: latest(run, evalKey(`penalty_${w.id}`)),
        },
      })),
    (run) =>
      (TABLE1_METHODS as readonly string[]).includes(run.method ?? "") ? run.method! : undefined,
  );
  const rows: TableRow[] = [];
  for (const task of TABLE1_TASKS) {
    for (const w of WINDOWS) {
      const found = pivot.get(`${task}|${w.id}`);
      const cells: Record<string, Cell> = {};
      for (const m of TABLE1_METHODS) {
        cells[m] = {
          ...(found?.get(m) ?? { stats: {}, runIds: [] }),
          paper: PAPER_TABLE1[task]?.[w.id]?.[m],
        };
      }
      // The paper colours the lowest penalty of each row (green is low).
      rows.push({ label: task, sub: w.label, cells, best: bestColumn(cells, "penalty", "min") });
    }
  }
  return {
    columns: TABLE1_METHODS.map((m) => ({ id: m, label: m })),
    metrics: ["reward", "penalty"],
    rows,
  };
}

// -- Tables II and III (velocity tasks) ---------------------------------------------------------

const PENALTY_METHODS = ["clipped-penalty", "fixed-penalty"];
/** Table II's row of the unbounded reward (fixed-penalty), which reports the actual velocity. */
const UNBOUNDED_ROW = "∞";
const CONSTRAINED_METHODS = ["constrained", "constrained-global"];

/** A velocity-task run: its evaluations report a velocity overshoot. */
export function isVelocityRun(run: Run): boolean {
  return Object.keys(run.summary ?? {}).some(
    (k) => k.startsWith("eval/") && k.endsWith("/overshoot"),
  );
}

function isConditional(run: Run): boolean {
  const tr = flattenConfig(run.config).target_range;
  return Array.isArray(tr) && tr.length === 2;
}

/** Number text as the rows and columns name it: "0.1", "0.0003". */
function numText(v: unknown): string {
  const n = Number(v);
  return Number.isFinite(n) && v !== null && v !== "" ? String(n) : paramText(v);
}

function velocityColumn(run: Run): string | undefined {
  if (CONSTRAINED_METHODS.includes(run.method ?? "")) return run.method!;
  const alpha = flattenConfig(run.config).alpha;
  if (PENALTY_METHODS.includes(run.method ?? "") && alpha !== null && alpha !== undefined) {
    return `alpha=${numText(alpha)}`;
  }
  return undefined;
}

function velocityColumns(
  pivot: Map<string, Map<string, Cell>>,
  paper: Record<string, Record<string, Pair>>,
) {
  // The paper's α columns are always shown (its numbers sit beside the user's), plus any other α.
  const cols = new Set<string>();
  for (const m of [...pivot.values()]) for (const c of m.keys()) cols.add(c);
  for (const m of Object.values(paper)) for (const c of Object.keys(m)) cols.add(c);
  const alphas = [...cols]
    .filter((c) => c.startsWith("alpha="))
    .sort((a, b) => Number(b.slice(6)) - Number(a.slice(6)));
  const cons = CONSTRAINED_METHODS.filter((c) => cols.has(c));
  return [...alphas, ...cons].map((id) => ({
    id,
    label: id.startsWith("alpha=") ? `α = ${id.slice(6)}` : id,
  }));
}

function velocityTable(
  pivot: Map<string, Map<string, Cell>>,
  paper: Record<string, Record<string, Pair>>,
  rowOrder: (a: string, b: string) => number,
): Table {
  const columns = velocityColumns(pivot, paper);
  const alphaCols = columns.map((c) => c.id).filter((c) => c.startsWith("alpha="));
  const rowIds = new Set([...pivot.keys(), ...Object.keys(paper)]);
  const rows = [...rowIds].sort(rowOrder).map((row) => {
    const cells: Record<string, Cell> = {};
    for (const c of columns) {
      cells[c.id] = {
        ...(pivot.get(row)?.get(c.id) ?? { stats: {}, runIds: [] }),
        paper: paper[row]?.[c.id],
      };
    }
    // The paper highlights the best constant α of each target bound: the smallest |overshoot|.
    // The unbounded row has no bound to overshoot (its cells are velocities): nothing is best.
    const best =
      row === UNBOUNDED_ROW ? undefined : bestColumn(cells, "delta", "minAbs", alphaCols);
    return { label: row, cells, best };
  });
  return { columns, metrics: ["delta", "penalty"], rows };
}

const byNumber = (a: string, b: string) =>
  Number(a.replace("∞", "Infinity")) - Number(b.replace("∞", "Infinity"));

/** Table II: fixed-target velocity runs; rows are targets ("∞" for the unclipped fixed penalty). */
export function buildTable2(runs: readonly Run[]): Table {
  const fixed = runs.filter((r) => isVelocityRun(r) && !isConditional(r));
  const pivot = pivotAverage(
    fixed,
    (run) => {
      const cfg = flattenConfig(run.config);
      // The unbounded row reports the actual velocity (the paper's Table II), the others v − target.
      const unbounded = run.method === "fixed-penalty";
      const row = unbounded ? UNBOUNDED_ROW : numText(cfg.target ?? cfg.bound);
      return [
        {
          row,
          values: {
            delta: latest(run, evalKey(unbounded ? "velocity" : "overshoot")),
            penalty: latest(run, evalKey("penalty_settled")),
          },
        },
      ];
    },
    velocityColumn,
  );
  return velocityTable(pivot, PAPER_TABLE2, byNumber);
}

/** The targets a conditional run was evaluated at, from its `eval/…/z=<z>/overshoot` keys. */
export function evaluatedTargets(run: Run): string[] {
  const zs = new Set<string>();
  for (const k of Object.keys(run.summary ?? {})) {
    const m = /^eval\/(?:sampled\/)?z=([^/]+)\/overshoot$/.exec(k);
    if (m) zs.add(m[1]);
  }
  return [...zs];
}

/** Table III: conditional velocity runs, one row per evaluated target. */
export function buildTable3(runs: readonly Run[]): Table {
  const cond = runs.filter((r) => isVelocityRun(r) && isConditional(r));
  const pivot = pivotAverage(
    cond,
    (run) =>
      evaluatedTargets(run).map((z) => ({
        row: numText(z),
        values: {
          delta: latest(run, evalKey("overshoot", z)),
          penalty: latest(run, evalKey("penalty_settled", z)),
        },
      })),
    velocityColumn,
  );
  return velocityTable(pivot, PAPER_TABLE3, byNumber);
}

/** A table as CSV rows: one column per (column, metric), plus the paper's numbers. */
export function tableCsvRows(table: Table): string[][] {
  const head = ["row", "window"];
  for (const c of table.columns) {
    for (const m of table.metrics)
      head.push(`${c.id} ${m} mean`, `${c.id} ${m} std`, `${c.id} ${m} paper`);
    head.push(`${c.id} n`);
  }
  const rows = table.rows.map((r) => {
    const out = [r.label, r.sub ?? ""];
    for (const c of table.columns) {
      const cell = r.cells[c.id];
      table.metrics.forEach((m, i) => {
        const s = cell?.stats[m];
        out.push(
          s?.n ? String(s.mean) : "",
          s?.n ? String(s.std) : "",
          cell?.paper ? String(cell.paper[i]) : "",
        );
      });
      out.push(String(cell?.runIds.length ?? 0));
    }
    return out;
  });
  return [head, ...rows];
}
