import { describe, expect, it } from "vitest";
import { paretoFrontier } from "./pareto";

describe("paretoFrontier", () => {
  // x = penalty (lower is better), y = reward (higher is better)
  const pts = [
    { x: 1, y: 0.5 }, // frontier
    { x: 2, y: 0.4 }, // dominated by 0
    { x: 3, y: 0.9 }, // frontier
    { x: 0.5, y: 0.1 }, // frontier (lowest penalty)
    { x: 4, y: 0.9 }, // dominated by 2 (same reward, more penalty)
    { x: NaN, y: 1 }, // ignored
  ];
  it("keeps exactly the non-dominated points, ordered by penalty", () => {
    expect(paretoFrontier(pts)).toEqual([3, 0, 2]);
  });
  it("flips the y direction for errors such as |overshoot|", () => {
    const err = [
      { x: 1, y: 0.3 },
      { x: 2, y: 0.1 },
      { x: 3, y: 0.2 },
    ];
    expect(paretoFrontier(err, true)).toEqual([0, 1]);
  });
  it("returns one vertex for duplicates and nothing for no points", () => {
    expect(
      paretoFrontier([
        { x: 1, y: 1 },
        { x: 1, y: 1 },
      ]),
    ).toEqual([0]);
    expect(paretoFrontier([])).toEqual([]);
  });
});
