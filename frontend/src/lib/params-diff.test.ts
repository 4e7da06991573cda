import { describe, expect, it } from "vitest";
import type { Run } from "../api/types";
import { paramsDiff } from "./params-diff";

const run = (id: number, method: string, config: Record<string, unknown>): Run =>
  ({ id, task: "cartpole-swingup", method, seed: 0, config, summary: {} }) as unknown as Run;

describe("paramsDiff", () => {
  it("keeps only the params that differ, nested ones flattened, a missing one as empty", () => {
    const d = paramsDiff([
      run(1, "constrained", { bound: 0.9, mpo: { eps: 0.1 }, steps: 100 }),
      run(2, "constrained", { bound: 0.8, mpo: { eps: 0.1 }, steps: 100 }),
      run(3, "unconstrained", { mpo: { eps: 0.2 }, steps: 100 }),
    ]);
    expect(d.rows.map((r) => r.key)).toEqual(["bound", "method", "mpo.eps"]);
    expect(d.rows[0].values).toEqual(["0.9", "0.8", ""]);
    expect(d.rows[2].differsFromFirst).toEqual([false, false, true]);
    expect(d.same).toBe(3); // task, seed, steps
  });
  it("reports nothing for identical runs", () => {
    const d = paramsDiff([run(1, "m", { a: [0, 1] }), run(2, "m", { a: [0, 1] })]);
    expect(d.rows).toEqual([]);
    expect(d.same).toBeGreaterThan(0);
  });
});
