import { describe, expect, it } from "vitest";
import type { Run } from "../api/types";
import {
  bestColumn,
  buildTable1,
  buildTable2,
  buildTable3,
  evaluatedTargets,
  tableCsvRows,
} from "./tables";

let nextId = 1;
function run(
  task: string,
  method: string,
  config: Record<string, unknown>,
  metrics: Record<string, number | string>,
): Run {
  const summary: Run["summary"] = {};
  for (const [k, v] of Object.entries(metrics))
    summary[k] = { latest: v, step: 100, min: null, max: null, count: 1 };
  return {
    id: nextId++,
    experiment_id: 1,
    name: null,
    status: "succeeded",
    config,
    tags: [],
    notes: null,
    seed: 0,
    task,
    method,
    created_at: "",
    started_at: null,
    ended_at: null,
    updated_at: "",
    summary,
  };
}

const t1 = (r: number, p: number | string, rl: number, pl: number) => ({
  "eval/sampled/reward_full": r,
  "eval/sampled/penalty_full": p,
  "eval/sampled/reward_last_half": rl,
  "eval/sampled/penalty_last_half": pl,
});

describe("Table I", () => {
  const runs = [
    run("cartpole-swingup", "constrained", {}, t1(0.8, 0.2, 0.9, 0.1)),
    run("cartpole-swingup", "constrained", {}, t1(1.0, 0.4, 1.0, 0.3)),
    run("cartpole-swingup", "unconstrained", {}, t1(0.9, 2.0, 1.0, 1.5)),
    run("cartpole-swingup", "original", {}, t1(0.9, "nan", 1.0, 0.05)),
    run("cartpole-swingup", "fixed-penalty", {}, t1(0, 0, 0, 0)), // not a Table I column
  ];
  const table = buildTable1(runs);
  const full = table.rows.find((r) => r.label === "cartpole-swingup" && r.sub === "full")!;
  const last = table.rows.find((r) => r.label === "cartpole-swingup" && r.sub === "last half")!;
  it("averages each cell over seeds", () => {
    expect(full.cells.constrained.stats.reward.mean).toBeCloseTo(0.9, 12);
    expect(full.cells.constrained.stats.penalty.mean).toBeCloseTo(0.3, 12);
    expect(full.cells.constrained.stats.penalty.std).toBeCloseTo(0.1, 12);
    expect(full.cells.constrained.runIds).toHaveLength(2);
  });
  it("skips non-finite values and highlights the lowest penalty per row", () => {
    expect(full.cells.original.stats.penalty.n).toBe(0);
    expect(full.best).toBe("constrained");
    expect(last.best).toBe("original");
  });
  it("shows the paper's numbers beside, for every task even without runs", () => {
    expect(full.cells.constrained.paper).toEqual([0.891, 0.302]);
    expect(table.rows).toHaveLength(6);
    const walk = table.rows.find((r) => r.label === "humanoid-walk")!;
    expect(walk.cells.constrained.runIds).toEqual([]);
  });
  it("exports mean, std and the paper's number per cell", () => {
    const csv = tableCsvRows(table);
    expect(csv[0].slice(0, 5)).toEqual([
      "row",
      "window",
      "constrained reward mean",
      "constrained reward std",
      "constrained reward paper",
    ]);
    expect(Number(csv[1][2])).toBeCloseTo(0.9, 12);
  });
});

describe("Tables II and III", () => {
  // what a velocity run's evaluation logs: the overshoot, the actual velocity (both after the
  // first 100 ms), and the penalty over the full episode (Table I's) and after 100 ms
  const vel = (method: string, cfg: Record<string, unknown>, o: number, p: number) =>
    run("cheetah-velocity", method, cfg, {
      "eval/sampled/overshoot": o,
      "eval/sampled/velocity": o + Number(cfg.target ?? 0),
      "eval/sampled/penalty_full": p + 1000, // the stand-still start: not Table II's penalty
      "eval/sampled/penalty_settled": p,
    });
  it("pivots fixed-target runs by target and α, best α by smallest |overshoot|", () => {
    const t = buildTable2([
      vel("clipped-penalty", { target: 0.1, alpha: 0.001 }, -0.02, 100),
      vel("clipped-penalty", { target: 0.1, alpha: 0.001 }, 0.0, 120),
      vel("clipped-penalty", { target: 0.1, alpha: 0.0003 }, 0.05, 110),
      vel("constrained", { target: 0.1 }, 0.0, 90),
      vel("fixed-penalty", { target: 0.1, alpha: 0.001 }, 1.2, 700),
    ]);
    // the paper's α columns are always there, so its numbers can sit beside the user's
    expect(t.columns.map((c) => c.id)).toEqual([
      "alpha=0.003",
      "alpha=0.001",
      "alpha=0.0003",
      "alpha=0.0001",
      "constrained",
    ]);
    expect(t.rows.find((r) => r.label === "0.2")!.cells["alpha=0.001"].runIds).toEqual([]);
    const row = t.rows.find((r) => r.label === "0.1")!;
    expect(row.cells["alpha=0.001"].stats.delta.mean).toBeCloseTo(-0.01, 12);
    expect(row.cells["alpha=0.001"].stats.penalty.mean).toBe(110);
    expect(row.best).toBe("alpha=0.001");
    expect(row.cells.constrained.paper).toEqual([0.01, 127.14]);
    expect(t.rows.map((r) => r.label)).toEqual(["0.1", "0.2", "0.3", "0.4", "0.5", "∞"]);
    // the unbounded row: the actual velocity (v, not v − target), and no α is "best" there
    const unbounded = t.rows.find((r) => r.label === "∞")!;
    expect(unbounded.cells["alpha=0.001"].stats.delta.mean).toBeCloseTo(1.3, 12);
    expect(unbounded.cells["alpha=0.001"].stats.penalty.mean).toBe(700);
    expect(unbounded.best).toBeUndefined();
  });
  it("gives conditional runs one row per evaluated target", () => {
    const r = run(
      "cheetah-velocity",
      "constrained",
      { target_range: [0, 0.5] },
      {
        "eval/sampled/overshoot": 0.01,
        "eval/sampled/z=0/overshoot": 0.02,
        "eval/sampled/z=0/penalty_full": 1080,
        "eval/sampled/z=0/penalty_settled": 80,
        "eval/sampled/z=0.5/overshoot": 0.04,
        "eval/sampled/z=0.5/penalty_full": 1300,
        "eval/sampled/z=0.5/penalty_settled": 300,
      },
    );
    expect(evaluatedTargets(r).sort()).toEqual(["0", "0.5"]);
    const t = buildTable3([r]);
    expect(t.rows.map((x) => x.label)).toEqual(["0", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6"]);
    const z5 = t.rows.find((x) => x.label === "0.5")!;
    expect(z5.cells.constrained.stats.penalty.mean).toBe(300);
    expect(t.rows[0].cells.constrained.paper).toEqual([0.0, 84.07]);
    expect(t.rows[1].cells.constrained.runIds).toEqual([]);
    // a conditional run does not land in the fixed-target table
    expect(
      buildTable2([r]).rows.every((x) => Object.values(x.cells).every((c) => !c.runIds.length)),
    ).toBe(true);
  });
  it("bestColumn ignores empty cells", () => {
    expect(bestColumn({ a: { stats: {}, runIds: [] } }, "delta", "min")).toBeUndefined();
  });
});
