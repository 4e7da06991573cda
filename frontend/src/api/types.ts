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

export const RUN_STATUSES: readonly RunStatus[] = [
  "queued",
  "running",
  "succeeded",
  "failed",
  "cancelled",
];

/** Live stream payloads (SSE `data:` of each event kind; see backend/api/routes/stream.py). */
export interface StreamMetrics {
  run_id: number;
  series: Record<string, { step: number[]; value: (number | string | null)[]; wall_time?: number[] }>;
}
export interface StreamStatus {
  run_id: number;
  status: string;
}
export interface StreamArtifact {
  run_id: number;
  artifact: Partial<Artifact>;
}
