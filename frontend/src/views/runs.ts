/**
 * Runs view: the table of runs with filters (text, status, task, method, param=value, tag, the
 * filter language, archived) sent to the API, sorted and paged by the server (PAGE_SIZE runs a
 * page: 10,000 runs cost what 100 do), configurable metric columns, selection → Compare, CSV
 * export of the same filters, and live refresh from the all-runs stream. Runs launched as jobs
 * show the job's progress and ETA (GET /api/jobs, matched by run_id) and cancel / retry buttons.
 */

import {
  ARCHIVED_CHOICES,
  api,
  queryFieldError,
  type Archived,
  type RunFilters,
} from "../api/client";
import { subscribe } from "../api/stream";
import { RUN_STATUSES, type Job, type Run, type RunStatus } from "../api/types";
import { fmtDuration, fmtNum, fmtSteps } from "../lib/format";
import { canCancel, canRetry, isActive, jobsByRun } from "../lib/jobs";
import {
  HEADLINE_KEYS,
  compareValues,
  durationSeconds,
  etaSeconds,
  latest,
  latestStep,
  paramOf,
  paramText,
  progress,
  summaryKeys,
} from "../lib/runs";
import { setQuery, type RouteContext } from "../router";
import { bulkBar } from "./runs-bulk";
import { getSelection, setSelection } from "../ui/selection";
import { debounce, h, mount, progressBar, statusBadge, throttle } from "../ui/dom";

interface Col {
  id: string;
  label: string;
  title?: string;
  value: (r: Run) => unknown;
  cell?: (r: Run) => Node | string;
  num?: boolean;
}

const COLS_KEY = "anycost.runs.columns";
export const PAGE_SIZE = 100;

/**
 * The server's `order_by` for a column, or null for the columns only the page in hand can be
 * sorted by (progress, duration: they come from jobs and clocks, not the store). A headline
 * column sorts by its first key on every page (runs with only a later key sort last).
 */
export function serverOrder(id: string): string | null {
  if (id === "id" || id === "name" || id === "status") return id;
  if (id.startsWith("p:")) {
    const name = id.slice(2);
    return ["task", "method", "seed"].includes(name) ? name : `params.${name}`;
  }
  if (id.startsWith("m:")) return `metrics.${id.slice(2)}`;
  if (id.startsWith("h:")) {
    // always its first key (the one the trainer logs): the same order on every page
    const key = (HEADLINE_KEYS[id.slice(2)] ?? [])[0];
    return key ? `metrics.${key}` : null;
  }
  return null;
}
const DEFAULT_METRIC_COLS = ["h:reward", "h:penalty"];

/**
 * The metric keys the shown columns read, as GET /api/runs' `summary_keys` (a trainer run has
 * ~75 keys, ~12 KB of summary a run: a page of 100 would be over 1 MB). Undefined (every key)
 * where a key holds the list's comma; "," (no key) for no metric column.
 */
export function summaryKeysParam(cols: readonly string[]): string | undefined {
  const keys = cols.flatMap((id) =>
    id.startsWith("h:") ? [...(HEADLINE_KEYS[id.slice(2)] ?? [])] : [id.slice(2)],
  );
  if (keys.some((k) => k.includes(","))) return undefined;
  return keys.length ? keys.join(",") : ",";
}

/** "alpha=0.001, target=0.1" → {alpha: "0.001", target: "0.1"} */
export function parseParamFilter(text: string): Record<string, string> {
  const out: Record<string, string> = {};
  for (const part of text.split(",")) {
    const i = part.indexOf("=");
    if (i > 0) out[part.slice(0, i).trim()] = part.slice(i + 1).trim();
  }
  return out;
}

const ARCHIVED_LABELS: Record<Archived, string> = {
  exclude: "active runs",
  include: "with archived",
  only: "archived only",
};

function archivedOf(v: string | null): Archived {
  return (ARCHIVED_CHOICES as readonly string[]).includes(v ?? "") ? (v as Archived) : "exclude";
}

function metricCol(id: string): Col {
  if (id.startsWith("h:")) {
    const name = id.slice(2);
    const keys = HEADLINE_KEYS[name] ?? [];
    return {
      id,
      label: `eval ${name}`,
      title: keys.join(" | "),
      value: (r) => latest(r, keys),
      num: true,
    };
  }
  const key = id.slice(2);
  return { id, label: key, title: key, value: (r) => latest(r, key), num: true };
}

function baseCols(): Col[] {
  const param = (name: string, label: string): Col => ({
    id: `p:${name}`,
    label,
    value: (r) => paramOf(r, name),
    cell: (r) => paramText(paramOf(r, name)),
  });
  return [
    {
      id: "id",
      label: "#",
      value: (r) => r.id,
      cell: (r) => h("a", { href: `/runs/${r.id}` }, String(r.id)),
      num: true,
    },
    {
      id: "name",
      label: "name",
      value: (r) => r.name ?? "",
      cell: (r) =>
        h(
          "span",
          null,
          h("a", { href: `/runs/${r.id}`, title: r.name ?? "" }, r.name ?? `run ${r.id}`),
          r.archived_at
            ? h("span", { class: "badge archived", title: `archived ${r.archived_at}` }, "archived")
            : null,
        ),
    },
    { id: "status", label: "status", value: (r) => r.status, cell: (r) => statusBadge(r.status) },
    param("task", "task"),
    param("method", "method"),
    param("bound", "bound"),
    param("alpha", "α"),
    param("target", "target"),
    param("seed", "seed"),
  ];
}

/** Progress of a run: its job's (steps done/total, steps/s, ETA) when it has one, else its metrics'. */
function progressCell(r: Run, job: Job | undefined): HTMLElement {
  if (job && (isActive(job.state) || job.progress.fraction !== null)) {
    const p = job.progress;
    const rate = p.steps_per_s ? ` · ${fmtNum(p.steps_per_s, 1)}/s` : "";
    const eta = p.eta_s !== null && job.state === "running" ? ` · ETA ${fmtDuration(p.eta_s)}` : "";
    const text =
      job.state === "queued"
        ? "queued"
        : `${fmtSteps(p.steps_done)}/${fmtSteps(p.steps_total)}${rate}${eta}`;
    return h(
      "div",
      {
        class: "progress-cell",
        dataset: {
          jobId: String(job.id),
          fraction: String(p.fraction ?? ""),
          eta: String(p.eta_s ?? ""),
        },
      },
      progressBar(p.fraction ?? undefined),
      h("span", { class: "muted small" }, text),
    );
  }
  const p = progress(r);
  const eta = etaSeconds(r);
  return h(
    "div",
    { class: "progress-cell" },
    progressBar(p),
    h(
      "span",
      { class: "muted small" },
      `${fmtSteps(latestStep(r))}${eta !== undefined ? ` · ETA ${fmtDuration(eta)}` : ""}`,
    ),
  );
}

function tailCols(
  jobs: Map<number, Job>,
  act: (job: Job, action: "cancel" | "retry") => void,
): Col[] {
  const fraction = (r: Run) => jobs.get(r.id)?.progress.fraction ?? progress(r);
  return [
    {
      id: "progress",
      label: "progress",
      value: fraction,
      cell: (r) => progressCell(r, jobs.get(r.id)),
    },
    {
      id: "duration",
      label: "duration",
      value: (r) => durationSeconds(r),
      cell: (r) => fmtDuration(durationSeconds(r)),
      num: true,
    },
    {
      id: "actions",
      label: "",
      title: "cancel or retry the run's job",
      value: (r) => jobs.get(r.id)?.state ?? "",
      cell: (r) => {
        const job = jobs.get(r.id);
        if (!job) return "";
        return h(
          "div",
          { class: "row-actions" },
          canCancel(job.state)
            ? h(
                "button",
                {
                  type: "button",
                  name: "cancel",
                  title: `cancel job ${job.id}`,
                  onclick: () => act(job, "cancel"),
                },
                "Cancel",
              )
            : null,
          canRetry(job.state)
            ? h(
                "button",
                {
                  type: "button",
                  name: "retry",
                  title: `queue job ${job.id} again (resumes from its checkpoint)`,
                  onclick: () => act(job, "retry"),
                },
                "Retry",
              )
            : null,
          job.state === "cancelling" ? h("span", { class: "muted small" }, "cancelling…") : null,
        );
      },
    },
  ];
}

export function runsView(root: HTMLElement, { query }: RouteContext): () => void {
  const filters: RunFilters = {
    q: query.get("q") ?? "",
    status: (query.get("status") ?? "") as RunStatus | "",
    task: query.get("task") ?? "",
    method: query.get("method") ?? "",
    params: parseParamFilter(query.get("param") ?? ""),
    tag: query.get("tag") ?? "",
    filter: query.get("filter") ?? "",
    archived: archivedOf(query.get("archived")),
  };
  let sort = query.get("sort") ?? "-id";
  let page = Math.max(0, Math.floor(Number(query.get("page") ?? 0)) || 0);
  let metricCols: string[] = (
    query.get("cols") ??
    localStorage.getItem(COLS_KEY) ??
    DEFAULT_METRIC_COLS.join(",")
  )
    .split(",")
    .filter(Boolean);
  let runs: Run[] = [];
  let metricKeys: string[] = []; // every key the page's runs have (the column picker's choices)
  let jobs = new Map<number, Job>();
  const fresh = new Set((query.get("new") ?? "").split(",").map(Number).filter(Boolean));
  let count = 0;
  const facets = { task: new Set<string>(), method: new Set<string>() };
  const selected = new Set(getSelection());
  let ctrl: AbortController | undefined;

  const syncUrl = () => {
    const q = new URLSearchParams();
    if (filters.q) q.set("q", filters.q);
    if (filters.status) q.set("status", filters.status);
    if (filters.task) q.set("task", filters.task);
    if (filters.method) q.set("method", filters.method);
    const p = Object.entries(filters.params ?? {})
      .map(([k, v]) => `${k}=${v}`)
      .join(",");
    if (p) q.set("param", p);
    if (filters.tag) q.set("tag", filters.tag);
    if (filters.filter) q.set("filter", filters.filter);
    if (filters.archived !== "exclude") q.set("archived", filters.archived ?? "");
    if (sort !== "-id") q.set("sort", sort);
    if (page > 0) q.set("page", String(page));
    setQuery(q);
  };

  // -- filter bar ---------------------------------------------------------------------------
  const select = (name: "status" | "task" | "method", options: string[]) =>
    h(
      "select",
      {
        name,
        "aria-label": name,
        onchange: (e: Event) => {
          (filters as Record<string, unknown>)[name] = (e.target as HTMLSelectElement).value;
          reload();
        },
      },
      h("option", { value: "" }, `all ${name === "status" ? "statuses" : name + "s"}`),
      options.map((o) =>
        h("option", { value: o, selected: (filters as Record<string, unknown>)[name] === o }, o),
      ),
    );
  const statusSel = select("status", [...RUN_STATUSES]);
  const taskSel = h("span");
  const methodSel = h("span");
  const search = h("input", {
    type: "search",
    name: "q",
    placeholder: "search: name, task, method, notes, params…",
    value: filters.q,
    class: "grow",
    oninput: debounce((e: Event) => {
      filters.q = (e.target as HTMLInputElement).value;
      reload();
    }, 250),
  });
  const paramIn = h("input", {
    type: "text",
    name: "param",
    placeholder: "param=value, …",
    title: "exact param values, e.g. alpha=0.001, target=0.1",
    value: query.get("param") ?? "",
    onchange: (e: Event) => {
      filters.params = parseParamFilter((e.target as HTMLInputElement).value);
      reload();
    },
  });
  const tagIn = h("input", {
    type: "text",
    name: "tag",
    placeholder: "tag",
    title: "only runs with this tag",
    value: filters.tag,
    class: "tag-filter",
    onchange: (e: Event) => {
      filters.tag = (e.target as HTMLInputElement).value.trim();
      reload();
    },
  });
  // The filter language (storage/run_filter.py): applied on Enter; a 422 shows the server's
  // message, which names the offending token and its column.
  const filterError = h("div", { class: "error filter-error", role: "alert", hidden: true });
  const filterIn = h("input", {
    type: "search",
    name: "filter",
    class: "grow mono",
    placeholder:
      "method = constrained and params.alpha < 0.01 and metrics.eval/reward > 0.9 and tags.paper",
    title:
      "fields: id name status task method seed notes experiment created_at, params.KEY, " +
      "metrics.KEY (latest value), tags.NAME; operators = != < <= > >= ~ (contains) !~; " +
      "and, or, not, ( )",
    value: filters.filter,
    onchange: (e: Event) => {
      filters.filter = (e.target as HTMLInputElement).value.trim();
      reload();
    },
  });
  const archivedSel = h(
    "select",
    {
      name: "archived",
      "aria-label": "archived runs",
      onchange: (e: Event) => {
        filters.archived = archivedOf((e.target as HTMLSelectElement).value);
        reload();
      },
    },
    ARCHIVED_CHOICES.map((v) =>
      h("option", { value: v, selected: filters.archived === v }, ARCHIVED_LABELS[v]),
    ),
  );
  const csv = h(
    "a",
    { class: "button", href: api.runsCsvUrl(filters), download: "runs.csv" },
    "CSV",
  );
  const compareBtn = h("a", { class: "button primary", href: "/compare" }, "Compare");
  const colPicker = h("details", { class: "dropdown" });
  const info = h("span", { class: "muted" });
  const pager = h("span", { class: "pager" });
  const table = h("table", { class: "runs-table" });
  const error = h("div", { class: "error", hidden: true });
  // tag or delete the selected runs (views/runs-bulk.ts)
  const bulk = bulkBar(
    () => runs.filter((r) => selected.has(r.id)),
    (deleted, archived = []) => {
      for (const id of deleted) selected.delete(id);
      // archived runs leave a table of active runs: a selection of rows no longer shown would
      // still reach Compare
      if (filters.archived === "exclude") for (const id of archived) selected.delete(id);
      updateCompare();
      reload();
    },
  );

  mount(
    root,
    h(
      "div",
      { class: "toolbar" },
      search,
      statusSel,
      taskSel,
      methodSel,
      paramIn,
      tagIn,
      colPicker,
      csv,
      compareBtn,
    ),
    h("div", { class: "toolbar filter-bar" }, filterIn, archivedSel),
    filterError,
    error,
    bulk.el,
    h("div", { class: "table-wrap" }, table),
    h("div", { class: "muted small footer-line" }, info, pager),
  );

  const renderFacets = () => {
    for (const r of runs) {
      if (r.task) facets.task.add(r.task);
      if (r.method) facets.method.add(r.method);
    }
    mount(taskSel, select("task", [...facets.task].sort()));
    mount(methodSel, select("method", [...facets.method].sort()));
  };

  const renderColPicker = () => {
    const keys = metricKeys.length ? metricKeys : summaryKeys(runs);
    const box = (id: string, label: string) =>
      h(
        "label",
        { class: "check" },
        h("input", {
          type: "checkbox",
          checked: metricCols.includes(id),
          onchange: (e: Event) => {
            metricCols = (e.target as HTMLInputElement).checked
              ? [...metricCols, id]
              : metricCols.filter((c) => c !== id);
            localStorage.setItem(COLS_KEY, metricCols.join(","));
            reload(false); // the summaries hold only the shown columns' keys: fetch the new one
          },
        }),
        label,
      );
    mount(
      colPicker,
      h("summary", { class: "button" }, "Columns"),
      h(
        "div",
        { class: "dropdown-body" },
        h("div", { class: "muted small" }, "headline (first key present)"),
        Object.keys(HEADLINE_KEYS).map((n) => box(`h:${n}`, `eval ${n}`)),
        h("div", { class: "muted small" }, "metric keys (latest value)"),
        keys.map((k) => box(`m:${k}`, k)),
      ),
    );
  };

  const updateCompare = () => {
    bulk.update();
    const ids = [...selected];
    setSelection(ids);
    compareBtn.setAttribute("href", `/compare?ids=${ids.join(",")}`);
    compareBtn.classList.toggle("disabled", ids.length === 0);
    compareBtn.textContent = ids.length ? `Compare (${ids.length})` : "Compare";
  };

  const act = async (job: Job, action: "cancel" | "retry") => {
    if (
      action === "cancel" &&
      !confirm(`Cancel job ${job.id} (run #${job.run_id})? A running job checkpoints and stops.`)
    )
      return;
    try {
      await (action === "cancel" ? api.cancelJob(job.id) : api.retryJob(job.id));
      error.hidden = true;
    } catch (e) {
      error.hidden = false;
      error.textContent = `Could not ${action} job ${job.id}: ${(e as Error).message}`;
    }
    void load();
  };

  const renderTable = () => {
    const cols = [...baseCols(), ...metricCols.map(metricCol), ...tailCols(jobs, act)];
    const desc = sort.startsWith("-");
    const sortCol = cols.find((c) => c.id === sort.replace(/^-/, "")) ?? cols[0];
    const byServer = serverOrder(sortCol.id) !== null;
    const rows = [...runs].sort((a, b) => {
      if (byServer) return 0; // the page came in this order (stable sort keeps it)
      const c = compareValues(sortCol.value(a), sortCol.value(b));
      const missing = (v: unknown) => v === undefined || v === null || v === "";
      // Missing values sort last in both directions.
      if (missing(sortCol.value(a)) || missing(sortCol.value(b))) return c;
      return desc ? -c : c;
    });
    const allBox = h("input", {
      type: "checkbox",
      "aria-label": "select all",
      checked: rows.length > 0 && rows.every((r) => selected.has(r.id)),
      onchange: (e: Event) => {
        for (const r of rows)
          (e.target as HTMLInputElement).checked ? selected.add(r.id) : selected.delete(r.id);
        updateCompare();
        renderTable();
      },
    });
    const head = h(
      "tr",
      null,
      h("th", null, allBox),
      cols.map((c) =>
        h(
          "th",
          {
            class: `sortable${c.num ? " num" : ""}${sortCol.id === c.id ? (desc ? " desc" : " asc") : ""}`,
            title:
              (c.title ?? `sort by ${c.label}`) +
              (serverOrder(c.id) === null ? " (sorts this page)" : ""),
            dataset: { col: c.id },
            onclick: () => {
              sort = sort === c.id ? `-${c.id}` : c.id;
              if (serverOrder(c.id) === null) {
                syncUrl();
                return renderTable();
              }
              page = 0;
              reload(false);
            },
          },
          c.label,
        ),
      ),
    );
    const body = rows.map((r) =>
      h(
        "tr",
        {
          dataset: { runId: String(r.id), jobState: jobs.get(r.id)?.state ?? "" },
          class: [selected.has(r.id) ? "selected" : "", fresh.has(r.id) ? "new" : ""]
            .join(" ")
            .trim(),
        },
        h(
          "td",
          null,
          h("input", {
            type: "checkbox",
            "aria-label": `select run ${r.id}`,
            checked: selected.has(r.id),
            onchange: (e: Event) => {
              (e.target as HTMLInputElement).checked ? selected.add(r.id) : selected.delete(r.id);
              updateCompare();
              (e.target as HTMLElement).closest("tr")?.classList.toggle("selected");
            },
          }),
        ),
        cols.map((c) =>
          h(
            "td",
            { class: c.num ? "num" : "", dataset: { col: c.id } },
            c.cell
              ? c.cell(r)
              : c.num
                ? fmtNum(c.value(r) as number | undefined)
                : paramText(c.value(r)),
          ),
        ),
      ),
    );
    mount(
      table,
      h("thead", null, head),
      h(
        "tbody",
        null,
        body.length
          ? body
          : h(
              "tr",
              null,
              h(
                "td",
                { colspan: cols.length + 1, class: "muted empty" },
                count === 0 && !hasFilters()
                  ? [
                      "No runs yet. ",
                      h("a", { href: "/launch" }, "Launch one"),
                      " or start one with `anycost train …`.",
                    ]
                  : "No runs match these filters.",
              ),
            ),
      ),
    );
    const first = count ? page * PAGE_SIZE + 1 : 0;
    info.textContent = `${first}–${page * PAGE_SIZE + runs.length} of ${count} runs`;
    renderPager();
  };

  const hasFilters = () =>
    Boolean(
      filters.q ||
      filters.status ||
      filters.task ||
      filters.method ||
      filters.tag ||
      filters.filter ||
      filters.archived !== "exclude" ||
      Object.keys(filters.params ?? {}).length,
    );

  const load = async () => {
    ctrl?.abort();
    ctrl = new AbortController();
    try {
      // Jobs are optional: runs logged from outside have none, and an old server has no jobs API.
      const sortId = sort.replace(/^-/, "");
      const by = serverOrder(sortId);
      const order_by = by ? `${sort.startsWith("-") ? "-" : ""}${by}` : "-id";
      const got = await api.listRuns(filters, PAGE_SIZE, ctrl.signal, {
        offset: page * PAGE_SIZE,
        order_by,
        summary_keys: summaryKeysParam(metricCols),
      });
      // The jobs of this page's runs only: a lab's newest 1000 jobs need not include them.
      const jobList = got.data.length
        ? await api
            .listJobs({ run_ids: got.data.map((r) => r.id).join(",") }, ctrl.signal)
            .catch((e: Error) =>
              e.name === "AbortError" ? Promise.reject(e) : { data: [] as Job[] },
            )
        : { data: [] as Job[] };
      runs = got.data;
      metricKeys = got.metric_keys ?? [];
      jobs = jobsByRun(jobList.data);
      count = got.count;
      if (!runs.length && page > 0 && count > 0) {
        page = Math.floor((count - 1) / PAGE_SIZE); // past the end (runs deleted): the last page
        syncUrl();
        return load();
      }
      error.hidden = true;
      filterError.hidden = true;
      filterIn.classList.remove("invalid");
    } catch (e) {
      if ((e as Error).name === "AbortError") return;
      const bad = queryFieldError(e, "filter");
      if (bad) {
        filterError.hidden = false;
        filterError.textContent = `Filter: ${bad}`;
        filterIn.classList.add("invalid");
        runs = [];
        count = 0;
        return renderTable();
      }
      error.hidden = false;
      error.textContent = `Could not load runs: ${(e as Error).message}`;
    }
    csv.setAttribute("href", api.runsCsvUrl(filters));
    renderFacets();
    renderColPicker();
    renderTable();
    bulk.update(); // a selection kept from before names runs only now loaded
  };
  /** Filters changed: back to the first page (a sort change passes false after setting it). */
  const reload = (firstPage = true) => {
    if (firstPage) page = 0;
    syncUrl();
    void load();
  };

  const renderPager = () => {
    const pages = Math.max(1, Math.ceil(count / PAGE_SIZE));
    const go = (p: number) => () => {
      page = Math.min(Math.max(p, 0), pages - 1);
      reload(false);
    };
    mount(
      pager,
      pages > 1
        ? [
            h("button", { type: "button", name: "prev-page", class: "button", disabled: page === 0, onclick: go(page - 1) }, "‹ Prev"), // prettier-ignore
            h("span", { class: "muted small" }, ` page ${page + 1} of ${pages} `),
            h("button", { type: "button", name: "next-page", class: "button", disabled: page >= pages - 1, onclick: go(page + 1) }, "Next ›"), // prettier-ignore
          ]
        : null,
    );
  };

  // Every task and method in the selects, whatever page or filter is shown (one small query).
  api
    .runFacets()
    .then((f) => {
      for (const t of f.task) facets.task.add(t);
      for (const m of f.method) facets.method.add(m);
      renderFacets();
    })
    .catch(() => undefined);
  updateCompare();
  void load();
  const refresh = throttle(() => void load(), 1500);
  const close = subscribe("/api/stream", {
    metrics: refresh,
    status: refresh,
    artifact: refresh,
    reconnected: refresh,
  });
  // Durations of running runs tick even without new data.
  const tick = setInterval(() => runs.some((r) => r.status === "running") && renderTable(), 5000);
  // Queued jobs start and running ones move on without a stream event for every step: poll
  // while any job is active.
  const poll = setInterval(
    () => [...jobs.values()].some((j) => isActive(j.state)) && refresh(),
    3000,
  );
  return () => {
    close();
    refresh.cancel();
    clearInterval(tick);
    clearInterval(poll);
    ctrl?.abort();
  };
}
