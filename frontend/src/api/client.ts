/**
 * The dashboard's only door to the backend: typed GET helpers over the REST API. Response
 * types come from the generated OpenAPI schema (schema.d.ts), so a changed backend model
 * shows up here as a type error at build time.
 */

import type { paths } from "./schema";
import type { RunStatus } from "./types";

type Json<P extends keyof paths> = paths[P] extends {
  get: { responses: { 200: { content: { "application/json": infer T } } } };
}
  ? T
  : never;

export class ApiError extends Error {
  constructor(
    public status: number,
    public detail: unknown,
    url: string,
  ) {
    super(`${status} ${typeof detail === "string" ? detail : JSON.stringify(detail)} (${url})`);
  }
}

type Query = Record<string, string | number | readonly (string | number)[] | null | undefined>;

/** Build "path?query", skipping empty values and joining lists with commas. */
export function withQuery(path: string, query: Query = {}): string {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(query)) {
    if (v === null || v === undefined || v === "") continue;
    q.set(k, Array.isArray(v) ? v.join(",") : String(v));
  }
  const s = q.toString();
  return s ? `${path}?${s}` : path;
}

async function get<T>(url: string, signal?: AbortSignal): Promise<T> {
  const res = await fetch(url, { signal, headers: { Accept: "application/json" } });
  if (!res.ok) {
    let detail: unknown = res.statusText;
    try {
      detail = (await res.json()).detail ?? detail;
    } catch {
      /* a body that is not JSON: keep the status text */
    }
    throw new ApiError(res.status, detail, url);
  }
  return (await res.json()) as T;
}

/** Filters of the runs table, shared by GET /api/runs and the CSV export. */
export interface RunFilters {
  q?: string;
  status?: RunStatus | "";
  task?: string;
  method?: string;
  /** param name → exact value, sent as `param.<name>=<value>` */
  params?: Record<string, string>;
}

export function runFilterQuery(f: RunFilters): Query {
  const q: Query = { q: f.q, status: f.status, task: f.task, method: f.method };
  for (const [k, v] of Object.entries(f.params ?? {})) q[`param.${k}`] = v;
  return q;
}

export interface SeriesQuery {
  keys?: readonly string[];
  x?: "step" | "wall_time";
  max_points?: number;
  after_step?: number;
}

export const api = {
  health: () => get<Json<"/api/health">>("/api/health"),
  listRuns: (f: RunFilters = {}, limit = 1000, signal?: AbortSignal) =>
    get<Json<"/api/runs">>(withQuery("/api/runs", { ...runFilterQuery(f), limit }), signal),
  runsCsvUrl: (f: RunFilters = {}) => withQuery("/api/runs.csv", runFilterQuery(f)),
  getRun: (id: number, signal?: AbortSignal) => get<Json<"/api/runs/{run_id}">>(`/api/runs/${id}`, signal),
  metricKeys: (id: number) => get<Json<"/api/runs/{run_id}/metric-keys">>(`/api/runs/${id}/metric-keys`),
  runMetrics: (id: number, q: SeriesQuery = {}, signal?: AbortSignal) =>
    get<Json<"/api/runs/{run_id}/metrics">>(withQuery(`/api/runs/${id}/metrics`, { ...q }), signal),
  metrics: (ids: readonly number[], q: SeriesQuery = {}, signal?: AbortSignal) =>
    get<Json<"/api/metrics">>(withQuery("/api/metrics", { run_ids: ids, ...q }), signal),
  artifacts: (id: number) => get<Json<"/api/runs/{run_id}/artifacts">>(`/api/runs/${id}/artifacts`),
  events: (id: number, kind?: string) =>
    get<Json<"/api/runs/{run_id}/events">>(withQuery(`/api/runs/${id}/events`, { kind })),
  fileUrl: (id: number, path: string) =>
    `/api/runs/${id}/files/${path.split("/").map(encodeURIComponent).join("/")}`,
  metricsCsvUrl: (id: number, keys?: readonly string[]) => withQuery(`/api/runs/${id}/metrics.csv`, { keys }),
};
