import { describe, expect, it } from "vitest";
import { appendPoints, decodeSeries, decodeValue, plotValue } from "./values";

describe("decodeValue", () => {
  it("turns the wire strings for non-finite values into numbers", () => {
    expect(decodeValue("nan")).toBeNaN();
    expect(decodeValue("inf")).toBe(Infinity);
    expect(decodeValue("-inf")).toBe(-Infinity);
    expect(decodeValue(null)).toBeNaN();
    expect(decodeValue(1.5)).toBe(1.5);
    expect(decodeValue("2.5")).toBe(2.5);
    expect(decodeValue("")).toBeNaN();
  });
  it("draws every non-finite value as a gap", () => {
    expect(["nan", "inf", "-inf", null].map(plotValue)).toEqual([null, null, null, null]);
    expect(plotValue(0)).toBe(0);
  });
});

describe("decodeSeries", () => {
  it("reads a columnar series over steps or wall time, gaps as null", () => {
    const s = { step: [1, 2, 3], value: [0.5, "nan", "inf"], wall_time: [10, 11, 12] };
    expect(decodeSeries(s)).toEqual({ x: [1, 2, 3], y: [0.5, null, null] });
    expect(decodeSeries(s, "wall_time").x).toEqual([10, 11, 12]);
  });
});

describe("appendPoints", () => {
  it("keeps x sorted, appends, inserts and replaces repeated steps", () => {
    const c = { x: [1, 3], y: [1, 3] as (number | null)[] };
    appendPoints(c, { x: [4, 2, 3], y: [4, 2, 30] });
    expect(c).toEqual({ x: [1, 2, 3, 4], y: [1, 2, 30, 4] });
  });
});
