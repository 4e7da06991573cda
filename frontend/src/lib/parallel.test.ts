import { describe, expect, it } from "vitest";
import type { Run } from "../api/types";
import { brushed, buildAxes, position } from "./parallel";

const run = (id: number, config: Record<string, unknown>, reward?: number): Run =>
  ({
    id,
    config,
    method: (config.method as string) ?? null,
    task: null,
    seed: null,
    status: "succeeded",
    summary:
      reward === undefined
        ? {}
        : { "eval/reward": { latest: reward, step: 1, min: 0, max: 1, count: 1 } },
  }) as unknown as Run;

const runs = [
  run(1, { alpha: 0.001, method: "penalty" }, 0.9),
  run(2, { alpha: 0.01, method: "penalty" }, 0.5),
  run(3, { alpha: 0.1, method: "constrained" }, 0.7),
  run(4, { alpha: 0.01, method: "constrained" }),
];

describe("parallel coordinates", () => {
  it("builds numeric and categorical axes, metrics from the latest values", () => {
    const axes = buildAxes(runs, ["alpha", "method"], ["eval/reward"]);
    expect(axes.map((a) => [a.label, a.kind])).toEqual([
      ["alpha", "num"],
      ["method", "cat"],
      ["eval/reward", "num"],
    ]);
    expect(axes[0].domain).toEqual([0.001, 0.1]);
    expect(axes[1].domain).toEqual(["constrained", "penalty"]);
    expect(axes[2].values).toEqual([0.9, 0.5, 0.7, null]);
    expect(position(axes[2], 0.7)).toBeCloseTo(0.5);
    expect(position(axes[1], "penalty")).toBe(1);
  });

  it("keeps the runs inside every brush; a run without the value is out", () => {
    const axes = buildAxes(runs, ["alpha", "method"], ["eval/reward"]);
    expect(brushed(axes, new Map(), 4)).toEqual([0, 1, 2, 3]);
    const top = new Map([["metric:eval/reward", [0.45, 1] as [number, number]]]);
    expect(brushed(axes, top, 4)).toEqual([0, 2]); // 0.9 and 0.7; run 4 has no reward
    top.set("param:method", [0.9, 1]);
    expect(brushed(axes, top, 4)).toEqual([0]);
  });
});
