import { describe, expect, it } from "vitest";
import { ema } from "./ema";

describe("ema", () => {
  it("returns the raw values at weight 0", () => {
    expect(ema([1, 2, 3], 0)).toEqual([1, 2, 3]);
  });
  it("is debiased: a constant series stays constant from the first point", () => {
    for (const v of ema([5, 5, 5, 5], 0.9)) expect(v).toBeCloseTo(5, 12);
  });
  it("follows the recurrence s_t = w s_{t-1} + (1 - w) y_t, divided by 1 - w^t", () => {
    const w = 0.5;
    const out = ema([0, 4], w);
    // acc after 2 points: 0.5*(0.5*0) + 0.5*4 = 2; debias 1 - 0.25 = 0.75
    expect(out[1]).toBeCloseTo(2 / 0.75, 12);
  });
  it("keeps gaps as gaps and carries the average across them", () => {
    const out = ema([2, null, 2, NaN], 0.6);
    expect(out[1]).toBeNull();
    expect(out[3]).toBeNull();
    expect(out[2]).toBeCloseTo(2, 12);
  });
  it("lags behind a step change", () => {
    const out = ema([0, 0, 0, 10, 10], 0.8) as number[];
    expect(out[3]).toBeGreaterThan(0);
    expect(out[3]).toBeLessThan(10);
    expect(out[4]).toBeGreaterThan(out[3]);
  });
});
