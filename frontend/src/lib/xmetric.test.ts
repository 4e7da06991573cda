import { describe, expect, it } from "vitest";
import { pairByStep } from "./xmetric";

describe("pairByStep", () => {
  it("pairs each y point with x at the same step, sorted by x", () => {
    const y = { x: [10, 20, 30], y: [0.2, 0.5, 0.9] };
    const x = { x: [10, 20, 30], y: [3.0, 1.0, 2.0] };
    expect(pairByStep(y, x)).toEqual({ x: [1.0, 2.0, 3.0], y: [0.5, 0.9, 0.2] });
  });

  it("takes x's last value before the step when x is logged less often", () => {
    const y = { x: [5, 10, 15, 20], y: [1, 2, 3, 4] };
    const x = { x: [10, 20], y: [0.5, 0.7] };
    // step 5 has no x yet: left out; 15 pairs with x at 10
    expect(pairByStep(y, x)).toEqual({ x: [0.5, 0.5, 0.7], y: [2, 3, 4] });
  });

  it("drops gaps and, on a log axis, x ≤ 0", () => {
    const y = { x: [1, 2, 3], y: [1, null, 3] };
    const x = { x: [1, 2, 3], y: [0, 2, 4] };
    expect(pairByStep(y, x)).toEqual({ x: [0, 4], y: [1, 3] });
    expect(pairByStep(y, x, true)).toEqual({ x: [4], y: [3] });
  });
});
