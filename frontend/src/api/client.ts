/**
 * The dashboard's only door to the backend: typed GET helpers over the REST API. Response
 * types come from the generated OpenAPI schema (schema.d.ts), so a changed backend model
 * shows up here as a type error at build time.
 */

import type { paths } from "./schema";
import type { ConfigSchema, RunStatus, TaskSpec } from "./types";

type Json<P extends keyof paths> = paths[P] extends {
  get: { responses: { 200: { content: { "application/json": infer T } } } };
}
  ? T
  : never;

/** The body a POST route returns with `code` (201 for creations, 200 for actions). */
type Posted<P extends keyof paths, C extends number = 200> = paths[P] extends {
  post: { responses: { [K in C]: { content: { "application/json": infer T } } } };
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

/**
 * Sent with every request: the backend refuses a write that carries neither a JSON body nor
 * this header (a cross-site page cannot add it without a CORS preflight the server never grants).
 */
export const CLIENT_HEADERS = { "X-Anycost-Client": "dashboard" } as const;

async function get<T>(url: string, signal?: AbortSignal): Promise<T> {
  return request<T>(url, { signal });
}

async function post<T>(url: string, body?: unknown): Promise<T> {
  return request<T>(url, {
    method: "POST",
    body: body === undefined ? undefined : JSON.stringify(body),
    headers: body === undefined ? {} : { "Content-Type": "application/json" },
  });
}

/** Fired on `window` when the server answers 401: the dashboard goes to its sign-in page. */
export const SIGNED_OUT_EVENT = "anycost:signed-out";

async function request<T>(url: string, init: RequestInit): Promise<T> {
  const headers = { Accept: "application/json", ...CLIENT_HEADERS, ...(init.headers ?? {}) };
  const res = await fetch(url, { ...init, headers });
  if (res.status === 401 && !url.startsWith("/api/session")) {
    window.dispatchEvent(new CustomEvent(SIGNED_OUT_EVENT));
  }
  if (!res.ok) {
    let detail: unknown = res.statusText;
    try {
      detail = (await res.json()).detail ?? detail;
    } catch {
      /* a body that is not JSON: keep the status text */
    }
    throw new ApiError(res.status, detail, url);
  }
  return (res.status === 204 ? undefined : await res.json()) as T;
}

/** Filters of the runs table, shared by GET /api/runs and the CSV export. */
export interface RunFilters {
  q?: string;
  status?: RunStatus | "";
  task?: string;
  method?: string;
  /** only these runs (one request for Compare) */
  run_ids?: readonly number[];
  /** param name → exact value, sent as `param.<name>=<value>` */
  params?: Record<string, string>;
  /** runs carrying this tag */
  tag?: string;
  /** the filter language: `method = constrained and params.alpha < 0.01 and tags.paper` */
  filter?: string;
  /** archived runs: left out (the default), shown too, or only them */
  archived?: Archived;
}

export const ARCHIVED_CHOICES = ["exclude", "include", "only"] as const;
export type Archived = (typeof ARCHIVED_CHOICES)[number];

/** The message of a 422 that names `field` of the query (e.g. the filter's token and column). */
export function queryFieldError(e: unknown, field: string): string | undefined {
  if (!(e instanceof ApiError) || e.status !== 422 || !Array.isArray(e.detail)) return undefined;
  const hit = (e.detail as { loc?: unknown[]; msg?: string }[]).find(
    (d) => Array.isArray(d.loc) && d.loc[0] === "query" && d.loc[1] === field,
  );
  return hit?.msg;
}

export function runFilterQuery(f: RunFilters): Query {
  const q: Query = {
    q: f.q,
    status: f.status,
    task: f.task,
    method: f.method,
    run_ids: f.run_ids,
    tag: f.tag,
    filter: f.filter?.trim(),
    archived: f.archived === "exclude" ? undefined : f.archived,
  };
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
  // -- the dashboard's sign-in (backend/api/routes/session.py): a cookie, not a stored token --
  session: () => get<Json<"/api/session">>("/api/session"),
  signIn: (token: string) => post<void>("/api/session", { token }),
  signOut: () => request<void>("/api/session", { method: "DELETE" }),
  listRuns: (
    f: RunFilters = {},
    limit = 1000,
    signal?: AbortSignal,
    page: { offset?: number; order_by?: string } = {},
  ) =>
    get<Json<"/api/runs">>(
      withQuery("/api/runs", { ...runFilterQuery(f), limit, ...page }),
      signal,
    ),
  runFacets: (signal?: AbortSignal) => get<Json<"/api/runs/facets">>("/api/runs/facets", signal),
  runsCsvUrl: (f: RunFilters = {}) => withQuery("/api/runs.csv", runFilterQuery(f)),
  getRun: (id: number, signal?: AbortSignal) =>
    get<Json<"/api/runs/{run_id}">>(`/api/runs/${id}`, signal),
  updateRun: (
    id: number,
    body: { tags?: string[]; notes?: string; name?: string; archived?: boolean },
  ) =>
    request<Json<"/api/runs/{run_id}">>(`/api/runs/${id}`, {
      method: "PATCH",
      body: JSON.stringify(body),
      headers: { "Content-Type": "application/json" },
    }),
  deleteRun: (id: number) => request<void>(`/api/runs/${id}`, { method: "DELETE" }),
  metricKeys: (id: number) =>
    get<Json<"/api/runs/{run_id}/metric-keys">>(`/api/runs/${id}/metric-keys`),
  runMetrics: (id: number, q: SeriesQuery = {}, signal?: AbortSignal) =>
    get<Json<"/api/runs/{run_id}/metrics">>(withQuery(`/api/runs/${id}/metrics`, { ...q }), signal),
  metrics: (ids: readonly number[], q: SeriesQuery = {}, signal?: AbortSignal) =>
    get<Json<"/api/metrics">>(withQuery("/api/metrics", { run_ids: ids, ...q }), signal),
  artifacts: (id: number) => get<Json<"/api/runs/{run_id}/artifacts">>(`/api/runs/${id}/artifacts`),
  events: (id: number, kind?: string) =>
    get<Json<"/api/runs/{run_id}/events">>(withQuery(`/api/runs/${id}/events`, { kind })),
  fileUrl: (id: number, path: string) =>
    `/api/runs/${id}/files/${path.split("/").map(encodeURIComponent).join("/")}`,
  metricsCsvUrl: (id: number, keys?: readonly string[]) =>
    withQuery(`/api/runs/${id}/metrics.csv`, { keys }),
  tasks: () => get<{ data: TaskSpec[]; count: number }>("/api/tasks"),

  // -- jobs and sweeps (backend/api/routes/jobs.py, sweeps.py) -------------------------------
  jobSchema: () => get<ConfigSchema>("/api/jobs/schema"),
  listJobs: (q: { state?: string; run_id?: number; limit?: number } = {}, signal?: AbortSignal) =>
    get<Json<"/api/jobs">>(withQuery("/api/jobs", { limit: 1000, ...q }), signal),
  getJob: (id: number) => get<Json<"/api/jobs/{job_id}">>(`/api/jobs/${id}`),
  submitJob: (body: { config: Record<string, unknown>; name?: string; experiment?: string }) =>
    post<Posted<"/api/jobs", 201>>("/api/jobs", body),
  cancelJob: (id: number) => post<Posted<"/api/jobs/{job_id}/cancel">>(`/api/jobs/${id}/cancel`),
  retryJob: (id: number) => post<Posted<"/api/jobs/{job_id}/retry">>(`/api/jobs/${id}/retry`),
  jobLogs: (id: number, tail = 200) =>
    get<Json<"/api/jobs/{job_id}/logs">>(withQuery(`/api/jobs/${id}/logs`, { tail })),
  jobLogStreamUrl: (id: number, tail = 200) => withQuery(`/api/jobs/${id}/logs/stream`, { tail }),
  presets: () => get<Json<"/api/sweeps/presets">>("/api/sweeps/presets"),
  createSweep: (body: SweepRequest) => post<Posted<"/api/sweeps", 201>>("/api/sweeps", body),
};

/** POST /api/sweeps: a preset (with `seeds`) or a base config × a grid. */
export interface SweepRequest {
  preset?: string;
  base?: Record<string, unknown>;
  grid?: Record<string, unknown[]>;
  seeds?: number;
  name?: string;
}
