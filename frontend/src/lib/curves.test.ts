import { describe, expect, it } from "vitest";
import { CurveSet, chartColumns, groupKeys, isRewardKey } from "./curves";

describe("CurveSet", () => {
  it("grows with live points and reports new keys", () => {
    const cs = new CurveSet();
    expect(
      cs.add({ "eval/reward": { step: [10, 20], value: [0.1, "nan"], wall_time: [100, 101] } }),
    ).toEqual(["eval/reward"]);
    expect(cs.add({ "eval/reward": { step: [30], value: [0.3], wall_time: [102] } })).toEqual([]);
    expect(cs.count("eval/reward")).toBe(3);
    expect(cs.get("eval/reward", "step")).toEqual({ x: [10, 20, 30], y: [0.1, null, 0.3] });
    expect(cs.get("eval/reward", "wall_time").x).toEqual([100, 101, 102]);
    // wall time is drawn as time since the run's first point
    cs.add({ "train/loss": { step: [5], value: [1], wall_time: [99] } });
    expect(cs.along("eval/reward", "wall_time").x).toEqual([1, 2, 3]);
    expect(cs.along("eval/reward", "step").x).toEqual([10, 20, 30]);
  });
});

describe("chartColumns", () => {
  it("gives x, raw, smoothed and a constant bound", () => {
    const cols = chartColumns({ x: [1, 2], y: [1, 1] }, 0.5, false, 0.9);
    expect(cols[0]).toEqual([1, 2]);
    expect(cols[1]).toEqual([1, 1]);
    expect(cols[2]).toEqual([1, 1]);
    expect(cols[3]).toEqual([0.9, 0.9]);
  });
  it("drops values a log axis cannot show", () => {
    expect(chartColumns({ x: [1, 2], y: [0, 2] }, 0, true)[1]).toEqual([null, 2]);
  });
});

describe("groupKeys", () => {
  it("puts eval first with the headline keys on top, then the other prefixes", () => {
    const g = groupKeys([
      "train/loss",
      "diag/q_r_bias",
      "eval/penalty",
      "eval/sampled/reward_full",
      "lagrange/lambda",
      "eval/reward",
      "misc",
    ]);
    // the diagnostics (critic bias, λ' at its clamp) right after the multiplier they explain
    expect(g.map((x) => x.group)).toEqual([
      "eval",
      "eval/sampled",
      "lagrange",
      "diag",
      "train",
      "other",
    ]);
    expect(g[0].keys).toEqual(["eval/reward", "eval/penalty"]);
  });
  it("knows which charts get the bound", () => {
    expect(isRewardKey("eval/sampled/reward_last_half")).toBe(true);
    expect(isRewardKey("eval/penalty")).toBe(false);
  });
});
