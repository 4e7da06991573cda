import { describe, expect, it } from "vitest";
import type { Job } from "../api/types";
import { canCancel, canRetry, jobsByRun } from "./jobs";

const job = (id: number, run_id: number | null, state: Job["state"] = "running") =>
  ({ id, run_id, state }) as Job;

describe("jobsByRun", () => {
  it("keeps the newest job of each run and skips jobs without a run", () => {
    const m = jobsByRun([job(3, 10, "failed"), job(7, 10, "queued"), job(5, 11), job(6, null)]);
    expect([...m.keys()].sort()).toEqual([10, 11]);
    expect(m.get(10)!.id).toBe(7);
    expect(m.get(11)!.id).toBe(5);
  });
});

describe("job actions", () => {
  it("cancels what has not ended and retries what failed or was cancelled", () => {
    expect(
      ["queued", "running", "cancelling", "succeeded", "failed", "cancelled"].filter((s) =>
        canCancel(s as Job["state"]),
      ),
    ).toEqual(["queued", "running"]);
    expect(
      ["queued", "running", "cancelling", "succeeded", "failed", "cancelled"].filter((s) =>
        canRetry(s as Job["state"]),
      ),
    ).toEqual(["failed", "cancelled"]);
  });
});
