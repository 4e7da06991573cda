/** Friendly names for the API types generated from the backend's OpenAPI (schema.d.ts). */

import type { components } from "./schema";

type S = components["schemas"];
export type Run = S["RunPublic"];
export type RunDetail = S["RunDetail"];
export type RunsPage = S["RunsPublic"];
export type MetricSummary = S["MetricSummary"];
export type Series = S["SeriesPublic"];
export type RunSeries = S["RunSeriesPublic"];
export type MultiRunSeries = S["MultiRunSeriesPublic"];
export type Artifact = S["ArtifactPublic"];
export type RunEvent = S["EventPublic"];
export type Health = S["Health"];
export type RunStatus = NonNullable<S["RunUpdate"]["status"]>;
export type Job = S["JobPublic"];
export type JobState = Job["state"];
export type JobProgress = S["Progress"];
export type JobLogs = S["LogsPublic"];
export type Preset = S["PresetPublic"];
export type Sweep = S["SweepPublic"];

/** One entry of GET /api/tasks (trainer/task_specs.py; typed loosely there, so spelled out here). */
export interface TaskSpec {
  name: string;
  reward_range: [number, number];
  default_bound: number;
  velocity_task: boolean;
  target_range: [number, number] | null;
  reward_unit?: string;
  episode_steps?: number;
  /** TrainConfig fields the task's preset sets (trainer/config.py PRESETS). */
  preset?: Record<string, unknown>;
}

/** A JSON-schema property of GET /api/jobs/schema (pydantic's output for TrainConfig). */
export interface SchemaProp {
  type?: string;
  anyOf?: SchemaProp[];
  items?: SchemaProp;
  prefixItems?: SchemaProp[];
  enum?: unknown[];
  default?: unknown;
  description?: string;
  title?: string;
  minimum?: number;
  maximum?: number;
  exclusiveMinimum?: number;
  exclusiveMaximum?: number;
}
export interface ConfigSchema {
  properties: Record<string, SchemaProp>;
  required?: string[];
  title?: string;
}

export const RUN_STATUSES: readonly RunStatus[] = [
  "queued",
  "running",
  "succeeded",
  "failed",
  "cancelled",
  "killed",
];

/** Live stream payloads (SSE `data:` of each event kind; see backend/api/routes/stream.py). */
export interface StreamMetrics {
  run_id: number;
  series: Record<
    string,
    { step: number[]; value: (number | string | null)[]; wall_time?: number[] }
  >;
}
export interface StreamStatus {
  run_id: number;
  status: string;
}
export interface StreamArtifact {
  run_id: number;
  artifact: Partial<Artifact>;
}
/** Refetch over REST: the client fell behind and its backlog was dropped ("behind"), or the run's
 * points after `after_step` were dropped by a resumed trainer ("rewind"). run_id null: every run. */
export interface StreamResync {
  run_id: number | null;
  reason: "behind" | "rewind";
  after_step?: number;
  discarded?: number;
}
