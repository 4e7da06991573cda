import { describe, expect, it } from "vitest";
import { fmtDuration, fmtNum, fmtTicks, toCsv } from "./format";

describe("fmtTicks", () => {
  it("uses just enough decimals to keep ticks apart", () => {
    expect(fmtTicks([0.005, 0.01, 0.015, 0.02])).toEqual(["0.005", "0.010", "0.015", "0.020"]);
    expect(fmtTicks([0, 0.5, 1])).toEqual(["0", "0.5", "1.0"]);
    // log axes: 0.05 must not round to "0"
    expect(fmtTicks([0.05, 0.1, 1])).toEqual(["0.05", "0.10", "1.00"]);
    expect(fmtTicks([0, 1, 2])).toEqual(["0", "1", "2"]);
  });
  it("scales env steps to k and M", () => {
    expect(fmtTicks([0, 5000, 10000, 15000])).toEqual(["0", "5k", "10k", "15k"]);
    expect(fmtTicks([12000, 12500, 13000])).toEqual(["12.0k", "12.5k", "13.0k"]);
    expect(fmtTicks([1e6, 2e6])).toEqual(["1M", "2M"]);
  });
});

describe("fmtNum and friends", () => {
  it("formats metric values, missing and non-finite ones", () => {
    expect(fmtNum(0.8912)).toBe("0.891");
    expect(fmtNum(undefined)).toBe("–");
    expect(fmtNum(Infinity)).toBe("∞");
    expect(fmtNum(104.2)).toBe("104.2");
  });
  it("formats durations and quotes CSV cells", () => {
    expect(fmtDuration(65)).toBe("1m 05s");
    expect(fmtDuration(3725)).toBe("1h 02m");
    expect(
      toCsv([
        ["a,b", 'q"'],
        [1, null],
      ]),
    ).toBe('"a,b","q"""\n1,\n');
  });
});
