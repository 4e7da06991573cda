import { describe, expect, it } from "vitest";
import type { Run } from "../api/types";
import { latestStep, progress } from "../lib/runs";
import { summaryKeysParam } from "./runs";

describe("summaryKeysParam", () => {
  it("asks for the keys the shown columns read, every candidate of a headline", () => {
    expect(summaryKeysParam(["h:reward", "m:learner/loss"])).toBe(
      "eval/reward,eval/reward_full,eval/sampled/reward_full,learner/loss",
    );
  });
  it("asks for no key without metric columns, and for every key where one holds a comma", () => {
    expect(summaryKeysParam([])).toBe(",");
    expect(summaryKeysParam(["m:a,b"])).toBeUndefined();
  });
});

describe("progress of a run listed with some keys only", () => {
  const run = (summary: Run["summary"], last_step?: number | null): Run =>
    ({ status: "running", config: { steps: 100 }, summary, last_step }) as unknown as Run;
  const eval10 = {
    "eval/reward": { latest: 0.5, step: 10, wall_time: 0, min: 0, max: 0, count: 1 },
  };
  it("takes the server's last step over the summary's", () => {
    expect(latestStep(run(eval10, 40))).toBe(40);
    expect(progress(run(eval10, 40))).toBe(0.4);
  });
  it("falls back on the summary's steps without one", () => {
    expect(latestStep(run(eval10))).toBe(10);
    expect(latestStep(run(eval10, null))).toBe(10);
  });
});
