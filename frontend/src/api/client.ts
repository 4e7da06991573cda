/**
 * The dashboard's only door to the backend, typed end to end from the generated OpenAPI schema
 * (schema.d.ts): every path is a key of `paths`, its path parameters, query and JSON body are
 * the schema's (`PathParams`, `QueryOf`, `BodyOf`), and so is what it returns. A changed backend
 * route or model shows up here as a type error at build time.
 */

import type { paths } from "./schema";
import type { ConfigSchema, RunStatus, TaskSpec } from "./types";

type Method = "get" | "post" | "patch" | "delete";
type Op<P extends keyof paths, M extends Method> = NonNullable<paths[P][M]>;

/** The JSON body a route takes (fields with a default are optional to send). */
export type BodyOf<P extends keyof paths, M extends Method> =
  Op<P, M> extends { requestBody?: { content: { "application/json": infer B } } } ? B : never;

/** The query parameters a route takes. */
export type QueryOf<P extends keyof paths, M extends Method = "get"> =
  Op<P, M> extends { parameters: { query?: infer Q } } ? NonNullable<Q> : never;

/** The path parameters of a route, e.g. `{ run_id: number }` for /api/runs/{run_id}. */
export type PathParams<P extends keyof paths> =
  Op<P, AnyMethod<P>> extends { parameters: { path?: infer T } } ? NonNullable<T> : never;
type AnyMethod<P extends keyof paths> = {
  [M in Method]: paths[P][M] extends undefined ? never : M;
}[Method];

/** A route's path with its parameters filled in: `pathOf("/api/runs/{run_id}", { run_id: 3 })`. */
export function pathOf<P extends keyof paths>(
  template: P,
  ...params: [PathParams<P>] extends [never] ? [] : [PathParams<P>]
): string {
  const values = (params[0] ?? {}) as Record<string, string | number>;
  return template.replace(/\{(\w+)(?::path)?\}/g, (_, name: string) => {
    const v = values[name];
    if (v === undefined) throw new Error(`${template}: no value for {${name}}`);
    return String(v).split("/").map(encodeURIComponent).join("/");
  });
}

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

/** A JSON body for `method` to `url` (its type checked by the caller's BodyOf). */
async function send<T>(method: "POST" | "PATCH", url: string, body?: unknown): Promise<T> {
  return request<T>(url, {
    method,
    body: body === undefined ? undefined : JSON.stringify(body),
    headers: body === undefined ? {} : { "Content-Type": "application/json" },
  });
}

const post = <T>(url: string, body?: unknown) => send<T>("POST", url, body);

/** What a PATCH route returns. */
type Patched<P extends keyof paths> = paths[P] extends {
  patch: { responses: { 200: { content: { "application/json": infer T } } } };
}
  ? T
  : never;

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

export function runFilterQuery(f: RunFilters): RunsQuery {
  const q: RunsQuery = {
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
  signIn: (token: string) =>
    post<void>("/api/session", { token } satisfies BodyOf<"/api/session", "post">),
  signOut: () => request<void>("/api/session", { method: "DELETE" }),
  listRuns: (
    f: RunFilters = {},
    limit = 1000,
    signal?: AbortSignal,
    page: Pick<QueryOf<"/api/runs">, "offset" | "order_by" | "summary_keys"> = {},
  ) =>
    get<Json<"/api/runs">>(
      withQuery("/api/runs", { ...runFilterQuery(f), limit, ...page } satisfies RunsQuery),
      signal,
    ),
  runFacets: (signal?: AbortSignal) => get<Json<"/api/runs/facets">>("/api/runs/facets", signal),
  runsCsvUrl: (f: RunFilters = {}) => withQuery("/api/runs.csv", runFilterQuery(f)),
  getRun: (id: number, signal?: AbortSignal) =>
    get<Json<"/api/runs/{run_id}">>(pathOf("/api/runs/{run_id}", { run_id: id }), signal),
  updateRun: (id: number, body: BodyOf<"/api/runs/{run_id}", "patch">) =>
    send<Patched<"/api/runs/{run_id}">>(
      "PATCH",
      pathOf("/api/runs/{run_id}", { run_id: id }),
      body,
    ),
  deleteRun: (id: number) =>
    request<void>(pathOf("/api/runs/{run_id}", { run_id: id }), { method: "DELETE" }),
  metricKeys: (id: number) =>
    get<Json<"/api/runs/{run_id}/metric-keys">>(
      pathOf("/api/runs/{run_id}/metric-keys", { run_id: id }),
    ),
  runMetrics: (id: number, q: SeriesQuery = {}, signal?: AbortSignal) =>
    get<Json<"/api/runs/{run_id}/metrics">>(
      withQuery(pathOf("/api/runs/{run_id}/metrics", { run_id: id }), {
        ...q,
      } satisfies Listed<QueryOf<"/api/runs/{run_id}/metrics">>),
      signal,
    ),
  metrics: (ids: readonly number[], q: SeriesQuery = {}, signal?: AbortSignal) =>
    get<Json<"/api/metrics">>(
      withQuery("/api/metrics", { run_ids: ids, ...q } satisfies Listed<QueryOf<"/api/metrics">>),
      signal,
    ),
  artifacts: (id: number) =>
    get<Json<"/api/runs/{run_id}/artifacts">>(
      pathOf("/api/runs/{run_id}/artifacts", { run_id: id }),
    ),
  events: (id: number, kind?: string) =>
    get<Json<"/api/runs/{run_id}/events">>(
      withQuery(pathOf("/api/runs/{run_id}/events", { run_id: id }), {
        kind,
      } satisfies QueryOf<"/api/runs/{run_id}/events">),
    ),
  fileUrl: (id: number, path: string) =>
    pathOf("/api/runs/{run_id}/files/{path}", { run_id: id, path }),
  metricsCsvUrl: (id: number, keys?: readonly string[]) =>
    withQuery(pathOf("/api/runs/{run_id}/metrics.csv", { run_id: id }), {
      keys,
    } satisfies Listed<QueryOf<"/api/runs/{run_id}/metrics.csv">>),
  tasks: () => get<{ data: TaskSpec[]; count: number }>("/api/tasks"),

  // -- jobs and sweeps (backend/api/routes/jobs.py, sweeps.py) -------------------------------
  jobSchema: () => get<ConfigSchema>("/api/jobs/schema"),
  listJobs: (q: QueryOf<"/api/jobs"> = {}, signal?: AbortSignal) =>
    get<Json<"/api/jobs">>(withQuery("/api/jobs", { limit: 1000, ...q }), signal),
  getJob: (id: number) =>
    get<Json<"/api/jobs/{job_id}">>(pathOf("/api/jobs/{job_id}", { job_id: id })),
  submitJob: (body: BodyOf<"/api/jobs", "post">) =>
    post<Posted<"/api/jobs", 201>>("/api/jobs", body),
  cancelJob: (id: number) =>
    post<Posted<"/api/jobs/{job_id}/cancel">>(pathOf("/api/jobs/{job_id}/cancel", { job_id: id })),
  retryJob: (id: number) =>
    post<Posted<"/api/jobs/{job_id}/retry">>(pathOf("/api/jobs/{job_id}/retry", { job_id: id })),
  jobLogs: (id: number, tail = 200) =>
    get<Json<"/api/jobs/{job_id}/logs">>(
      withQuery(pathOf("/api/jobs/{job_id}/logs", { job_id: id }), {
        tail,
      } satisfies QueryOf<"/api/jobs/{job_id}/logs">),
    ),
  jobLogStreamUrl: (id: number, tail = 200) =>
    withQuery(pathOf("/api/jobs/{job_id}/logs/stream", { job_id: id }), {
      tail,
    } satisfies QueryOf<"/api/jobs/{job_id}/logs/stream">),
  presets: () => get<Json<"/api/sweeps/presets">>("/api/sweeps/presets"),
  createSweep: (body: SweepRequest) => post<Posted<"/api/sweeps", 201>>("/api/sweeps", body),
};

/** A query whose list parameters the client sends joined by commas (`run_ids=1,2,3`). */
type Listed<Q> = { [K in keyof Q]: Q[K] | readonly (string | number)[] };

/** GET /api/runs's query: the schema's, plus the `param.<name>=<value>` filters. */
type RunsQuery = Listed<QueryOf<"/api/runs">> & { [k: `param.${string}`]: string };

/** POST /api/sweeps: a preset (with `seeds`) or a base config × a grid. */
export type SweepRequest = BodyOf<"/api/sweeps", "post">;
