/**
 * Jobs beside runs: every job owns one run (run_id), a retried job keeps its run, so the newest
 * job of a run is the one whose progress, ETA and buttons the Runs table shows.
 */

import type { Job, JobState } from "../api/types";

/** run id → its newest job. */
export function jobsByRun(jobs: readonly Job[]): Map<number, Job> {
  const out = new Map<number, Job>();
  for (const j of jobs) {
    if (j.run_id === null) continue;
    const seen = out.get(j.run_id);
    if (!seen || j.id > seen.id) out.set(j.run_id, j);
  }
  return out;
}

/** A job that has not ended can be cancelled (the API answers 409 once it has). */
export function canCancel(state: JobState): boolean {
  return state === "queued" || state === "running";
}

/** A failed or cancelled job can be queued again; it resumes from its last checkpoint. */
export function canRetry(state: JobState): boolean {
  return state === "failed" || state === "cancelled";
}

/** Whether a job is still going (its row's progress bar moves). */
export function isActive(state: JobState): boolean {
  return state === "queued" || state === "running" || state === "cancelling";
}
