import { describe, expect, it } from "vitest";
import { aggregateSeeds, bandHalfWidth, commonX, interpolate, meanStd } from "./aggregate";

describe("interpolate", () => {
  const c = { x: [0, 10, 20], y: [0, 10, null] as (number | null)[] };
  it("is linear between points and exact on them", () => {
    expect(interpolate(c, 5)).toBe(5);
    expect(interpolate(c, 10)).toBe(10);
  });
  it("is null outside the curve's range and next to a gap", () => {
    expect(interpolate(c, -1)).toBeNull();
    expect(interpolate(c, 21)).toBeNull();
    expect(interpolate(c, 15)).toBeNull();
  });
});

describe("aggregateSeeds", () => {
  it("gives mean ± population std on the union of steps", () => {
    const a = { x: [0, 10], y: [1, 3] };
    const b = { x: [0, 5, 10], y: [3, 4, 5] };
    const band = aggregateSeeds([a, b]);
    expect(band.x).toEqual([0, 5, 10]);
    // at x=5: a interpolates to 2, b is 4 → mean 3, std 1
    expect(band.mean).toEqual([2, 3, 4]);
    expect(band.std).toEqual([1, 1, 1]);
    expect(band.lo[1]).toBe(2);
    expect(band.hi[1]).toBe(4);
    expect(band.n).toEqual([2, 2, 2]);
  });
  it("stops counting a run past its last point", () => {
    const band = aggregateSeeds([
      { x: [0, 10], y: [1, 1] },
      { x: [0, 10, 20], y: [3, 3, 7] },
    ]);
    expect(band.n).toEqual([2, 2, 1]);
    expect(band.mean[2]).toBe(7);
    expect(band.std[2]).toBe(0);
  });
  it("uses an even grid when the union is large", () => {
    const x = commonX([{ x: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10], y: [] }], 3);
    expect(x).toEqual([0, 5, 10]);
  });
});

describe("meanStd", () => {
  it("skips missing values", () => {
    expect(meanStd([1, undefined, 3])).toEqual({ mean: 2, std: 1, n: 2 });
    expect(meanStd([]).n).toBe(0);
  });
});

describe("band half-widths", () => {
  it("gives std, the standard error and the 95% CI from the same band", () => {
    // three seeds at one x: 1, 2, 3 → mean 2, population std √(2/3), sample std 1
    const band = aggregateSeeds([
      { x: [0], y: [1] },
      { x: [0], y: [2] },
      { x: [0], y: [3] },
    ]);
    expect(bandHalfWidth(band, "std")[0]).toBeCloseTo(Math.sqrt(2 / 3), 12);
    expect(bandHalfWidth(band, "sem")[0]).toBeCloseTo(1 / Math.sqrt(3), 12);
    expect(bandHalfWidth(band, "ci95")[0]).toBeCloseTo((4.303 * 1) / Math.sqrt(3), 3);
  });
  it("has no error band where one curve is left", () => {
    const band = aggregateSeeds([
      { x: [0, 1], y: [1, 1] },
      { x: [0], y: [3] },
    ]);
    expect(band.n).toEqual([2, 1]);
    expect(bandHalfWidth(band, "sem")[1]).toBeNull();
    expect(bandHalfWidth(band, "std")[1]).toBe(0);
  });
});
