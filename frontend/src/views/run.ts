/**
 * Run view: a run's config, status and artifacts, and its metric charts grouped by prefix,
 * with EMA smoothing over the faint raw curve, the constraint bound on reward charts, synced
 * cursors and zoom, and live points from /api/runs/{id}/stream drawn on the next frame.
 */

import type uPlot from "uplot";
import { api } from "../api/client";
import { subscribe } from "../api/stream";
import type { Artifact, RunDetail } from "../api/types";
import { ChartGroup } from "../charts/timeseries";
import { color } from "../charts/theme";
import { CurveSet, chartColumns, groupKeys, isRewardKey, positiveX } from "../lib/curves";
import { fmtDuration, fmtNum, fmtSteps } from "../lib/format";
import {
  HEADLINE_KEYS,
  durationSeconds,
  etaSeconds,
  flattenConfig,
  paramText,
  progress,
} from "../lib/runs";
import { curateControls } from "./run-curate";
import { setQuery, type RouteContext } from "../router";
import { chartControls, readChartState } from "../ui/controls";
import { debounce, h, mount, progressBar, statusBadge } from "../ui/dom";
import { mountLogTail } from "./run-logs";
import { rerunCard } from "./run-rerun";
import { viserCard } from "./run-viser";

interface ChartEntry {
  u: uPlot;
  card: HTMLElement;
}

export function runView(root: HTMLElement, { params, query }: RouteContext): () => void {
  const id = Number(params.id);
  const st = readChartState(query);
  let filter = query.get("keys") ?? "";
  let run: RunDetail | undefined;
  const curves = new CurveSet();
  let group = new ChartGroup();
  const charts = new Map<string, ChartEntry>();
  const dirty = new Set<string>();
  let frame = 0;

  const header = h("div", { class: "run-header" });
  const cards = h("div", { class: "cards" });
  const configCard = h("section", { class: "card config-card" });
  const latestCard = h("section", { class: "card" });
  const artifactsCard = h("section", { class: "card" });
  const sections = h("div", { class: "sections" });
  const error = h("div", { class: "error", hidden: true });
  const ended = h("div", { class: "error run-ended", hidden: true }); // why it failed / was killed
  const keyFilter = h("input", {
    type: "search",
    name: "keys",
    placeholder: "filter charts by key…",
    value: filter,
    oninput: debounce((e: Event) => {
      filter = (e.target as HTMLInputElement).value;
      const q = new URLSearchParams(location.search);
      filter ? q.set("keys", filter) : q.delete("keys");
      setQuery(q);
      buildSections();
    }, 200),
  });
  const rerun = rerunCard(id); // open in Rerun, λ heatmaps (views/run-rerun.ts)
  const viser = viserCard(id); // views/run-viser.ts
  cards.append(configCard, latestCard, artifactsCard, rerun.el, viser.el);
  mount(
    root,
    error,
    header,
    ended,
    h(
      "div",
      { class: "toolbar" },
      chartControls(st, (what) => (what === "smooth" ? redrawAll() : buildSections())),
      keyFilter,
    ),
    cards,
    sections,
  );
  const closeLogs = mountLogTail(root, id); // the job's live log tail, below the charts

  const bound = () => {
    const b = Number(run ? flattenConfig(run.config).bound : NaN);
    return run && run.config && flattenConfig(run.config).bound != null && Number.isFinite(b)
      ? b
      : null;
  };

  const renderHeader = () => {
    if (!run) return;
    const p = progress(run);
    const eta = etaSeconds(run);
    mount(
      header,
      h("h1", null, `#${run.id} ${run.name ?? ""}`, " ", statusBadge(run.status)),
      h(
        "div",
        { class: "meta" },
        [
          ["experiment", run.experiment],
          ["task", run.task],
          ["method", run.method],
          ["seed", run.seed],
          ["bound", flattenConfig(run.config).bound],
          ["α", flattenConfig(run.config).alpha],
        ]
          .filter(([, v]) => v !== null && v !== undefined)
          .map(([k, v]) =>
            h("span", { class: "meta-item" }, h("span", { class: "muted" }, `${k} `), paramText(v)),
          ),
        h(
          "span",
          { class: "meta-item" },
          h("span", { class: "muted" }, "duration "),
          fmtDuration(durationSeconds(run)),
        ),
        eta !== undefined
          ? h(
              "span",
              { class: "meta-item" },
              h("span", { class: "muted" }, "ETA "),
              fmtDuration(eta),
            )
          : null,
        h("span", { class: "meta-item grow" }, progressBar(p)),
        h(
          "a",
          {
            class: "button",
            href: api.metricsCsvUrl(run.id),
            download: `run-${run.id}-metrics.csv`,
          },
          "metrics CSV",
        ),
        h("a", { class: "button", href: `/compare?ids=${run.id}` }, "compare…"),
      ),
    );
  };

  const renderConfig = () => {
    if (!run) return;
    // the config, and the params a script logged beside it (run.log_params, an import's source)
    const flat: Record<string, unknown> = { ...flattenConfig(run.config) };
    for (const [k, v] of Object.entries(run.params ?? {}))
      if (!k.startsWith(PROVENANCE) && !(k in flat)) flat[k] = v;
    // notes being typed when a status event or a tag change re-renders the card stay as typed
    const box = configCard.querySelector<HTMLTextAreaElement>("textarea[name=notes]");
    const draft = box && box.dataset.saved !== box.value ? box.value : undefined;
    mount(
      configCard,
      h("h2", null, "Config"),
      h(
        "div",
        { class: "kv-scroll" },
        h(
          "table",
          { class: "kv" },
          Object.keys(flat)
            .sort()
            .map((k) =>
              h("tr", null, h("th", null, k), h("td", { class: "mono" }, paramText(flat[k]))),
            ),
        ),
      ),
      curateControls(
        run,
        (saved) => {
          run = saved;
          renderHeader();
          renderConfig();
        },
        draft,
      ), // tags, notes, delete (views/run-curate.ts)
      provenanceTable(run),
    );
  };

  const renderLatest = () => {
    const rows: [string, string, number | undefined, number | undefined][] = [];
    for (const [name, cands] of Object.entries(HEADLINE_KEYS)) {
      const key = cands.find((k) => curves.has(k));
      if (!key) continue;
      const c = curves.get(key, "step");
      let i = c.y.length - 1;
      while (i >= 0 && c.y[i] === null) i--;
      rows.push([name, key, i >= 0 ? (c.y[i] as number) : undefined, i >= 0 ? c.x[i] : undefined]);
    }
    mount(
      latestCard,
      h("h2", null, "Latest evaluation"),
      rows.length
        ? h(
            "table",
            { class: "kv" },
            rows.map(([name, key, v, step]) =>
              h(
                "tr",
                { dataset: { key } },
                h("th", { title: key }, name),
                h("td", { class: "num mono", dataset: { latest: name } }, fmtNum(v)),
                h("td", { class: "muted small" }, step !== undefined ? `@ ${fmtSteps(step)}` : ""),
              ),
            ),
          )
        : h("p", { class: "muted" }, "No evaluation yet."),
    );
    latestCard.hidden = !rows.length && !run?.task; // a script's run without eval keys
  };

  const renderArtifacts = async () => {
    let list: Artifact[] = [];
    try {
      list = (await api.artifacts(id)).data;
    } catch {
      /* shown as empty; the run itself reports load errors */
    }
    mount(
      artifactsCard,
      h("h2", null, `Artifacts (${list.length})`),
      list.length
        ? h(
            "div",
            { class: "kv-scroll" },
            h(
              "table",
              { class: "kv artifacts" },
              list.map((a) =>
                h(
                  "tr",
                  null,
                  h("td", null, h("span", { class: "tag" }, a.kind)),
                  h(
                    "td",
                    null,
                    h(
                      "a",
                      { href: api.fileUrl(id, a.path), download: a.path.split("/").pop() },
                      a.path,
                    ),
                  ),
                  h(
                    "td",
                    { class: "muted small num" },
                    a.step !== null ? `@ ${fmtSteps(a.step)}` : "",
                  ),
                  h("td", { class: "muted small num" }, `${(a.size / 1024).toFixed(1)} KiB`),
                ),
              ),
            ),
          )
        : h("p", { class: "muted" }, "No artifacts yet."),
    );
  };

  const columns = (key: string) =>
    chartColumns(
      positiveX(curves.along(key, st.x), st.logX),
      st.smooth,
      st.logY,
      isRewardKey(key) ? bound() : null,
    );

  const addChart = (key: string, grid: HTMLElement, i: number) => {
    const el = h("div", { class: "chart-el" });
    const card = h(
      "div",
      { class: "chart-card", dataset: { key, points: String(curves.count(key)) } },
      el,
    );
    grid.append(card);
    const c = color(i);
    const b = isRewardKey(key) ? bound() : null;
    const u = group.add(
      el,
      {
        title: key,
        xTime: st.x === "wall_time",
        logY: st.logY,
        logX: st.logX,
        lines: [
          { label: "raw", color: c, faint: true },
          { label: st.smooth > 0 ? `EMA ${st.smooth.toFixed(2)}` : "value", color: c },
          ...(b !== null
            ? [
                {
                  label: `bound ${b}`,
                  color:
                    getComputedStyle(document.documentElement).getPropertyValue("--bound").trim() ||
                    "#dc2626",
                  dash: [6, 4],
                  width: 1.25,
                },
              ]
            : []),
        ],
      },
      columns(key),
    );
    charts.set(key, { u, card });
  };

  /** Rebuild every section (new keys, x axis or log scale changed). */
  const buildSections = () => {
    group.destroy();
    group = new ChartGroup();
    charts.clear();
    const keys = curves
      .keys()
      .filter((k) => !filter || k.toLowerCase().includes(filter.toLowerCase()));
    if (!keys.length) {
      mount(
        sections,
        h(
          "p",
          { class: "muted empty" },
          curves.keys().length
            ? "No metric matches the filter."
            : "No metrics logged yet — charts appear as points arrive.",
        ),
      );
      return;
    }
    mount(sections);
    groupKeys(keys).forEach(({ group: name, keys: ks }) => {
      const grid = h("div", { class: "chart-grid" });
      // Per-target evaluation groups of conditional runs are many: closed until asked for.
      const open = !name.includes("z=");
      const det = h(
        "details",
        { class: "section", open, dataset: { group: name } },
        h(
          "summary",
          null,
          h("span", { class: "section-title" }, name),
          h("span", { class: "muted small" }, ` ${ks.length} chart${ks.length > 1 ? "s" : ""}`),
        ),
        grid,
      );
      sections.append(det);
      const fill = () => {
        if (grid.childElementCount) return;
        ks.forEach((k, i) => addChart(k, grid, i));
      };
      if (open) fill();
      else det.addEventListener("toggle", () => det.open && fill());
    });
  };

  const redrawAll = () => {
    for (const [key, { u }] of charts) {
      u.setSeries(2, {
        label: st.smooth > 0 ? `EMA ${st.smooth.toFixed(2)}` : "value",
      } as uPlot.Series);
      group.update(u, columns(key));
    }
  };

  const flush = () => {
    frame = 0;
    for (const key of dirty) {
      const c = charts.get(key);
      if (!c) continue;
      group.update(c.u, columns(key));
      c.card.dataset.points = String(curves.count(key));
    }
    dirty.clear();
    renderLatest();
  };

  // A failed run says why: the trainer and the client log an `error` event with the
  // exception's message, a run stopped by a signal a `killed` one.
  const renderEnded = async () => {
    const kind = run?.status === "failed" ? "error" : run?.status === "killed" ? "killed" : null;
    const last = kind ? (await api.events(id, kind).catch(() => ({ data: [] }))).data.at(-1) : null;
    const p = (last?.payload ?? {}) as { type?: unknown; message?: unknown };
    const why = [p.type, p.message].filter((v) => typeof v === "string" && v).join(": ");
    ended.hidden = !why;
    ended.textContent = why ? `${run?.status}: ${why}` : "";
  };

  const loadRun = async () => {
    run = await api.getRun(id);
    // Rollouts, λ heatmaps and live viewers come from the trainer: a run a script logged (or an
    // import) has no task, and none of them
    rerun.el.hidden = viser.el.hidden = !run.task;
    renderHeader();
    renderConfig();
    void renderEnded();
  };

  const loadAll = async () => {
    try {
      await loadRun();
      const res = await api.runMetrics(id, { max_points: 2000 });
      curves.add(res.series);
      error.hidden = true;
    } catch (e) {
      error.hidden = false;
      error.textContent = `Could not load run ${id}: ${(e as Error).message}`;
      return;
    }
    renderLatest();
    buildSections();
    void renderArtifacts();
    void rerun.refresh();
  };

  const reload = () => {
    curves.clear();
    return loadAll();
  };

  // History is read once the stream is open, so no point falls between the two (a point seen by
  // both is stored once: curves replace a repeated step). Without a stream, read it anyway.
  let loaded = false;
  const loadOnce = () => {
    if (loaded) return;
    loaded = true;
    clearTimeout(fallback);
    void loadAll();
  };
  const fallback = setTimeout(loadOnce, 1500);
  const close = subscribe(`/api/runs/${id}/stream`, {
    opened: loadOnce,
    metrics: (m) => {
      if (m.run_id !== id) return;
      const fresh = curves.add(m.series);
      if (fresh.length) {
        buildSections();
        renderLatest();
        return;
      }
      for (const k of Object.keys(m.series)) dirty.add(k);
      if (!frame) frame = requestAnimationFrame(flush);
    },
    status: (s) => {
      if (s.run_id !== id || !run) return;
      run = { ...run, status: s.status };
      renderHeader();
      void loadRun();
    },
    artifact: () => {
      void renderArtifacts();
      void rerun.refresh();
    },
    // After a drop or a resync the stored series may have lost points (a resumed run rewinds
    // to its checkpoint), so the curves are read again from scratch, not merged.
    reconnected: () => void reload(),
    resync: (r) => (r.run_id === null || r.run_id === id) && void reload(),
  });
  const tick = setInterval(() => run?.status === "running" && renderHeader(), 5000);
  return () => {
    close();
    closeLogs();
    clearTimeout(fallback);
    clearInterval(tick);
    if (frame) cancelAnimationFrame(frame);
    group.destroy();
  };
}

/** Where the run came from (storage/provenance.py's `provenance.*` params) and when it ran. */
function provenanceTable(run: RunDetail): HTMLElement | null {
  const rows: [string, string][] = Object.entries(run.params ?? {})
    .filter(([k]) => k.startsWith(PROVENANCE))
    .map(([k, v]) => [k.slice(PROVENANCE.length), v ?? ""]);
  for (const [k, v] of [
    ["started", run.started_at],
    ["ended", run.ended_at],
  ] as const) {
    if (v) rows.push([k, new Date(v).toLocaleString()]);
  }
  if (!rows.length) return null;
  // folded: the config above is what a run page is read for; this answers "which commit?"
  return h(
    "details",
    { class: "provenance" },
    h("summary", null, "Provenance"),
    h(
      "table",
      { class: "kv" },
      rows.map(([k, v]) =>
        h("tr", { "data-key": k }, h("th", null, k), h("td", { class: "mono" }, v)),
      ),
    ),
  );
}
const PROVENANCE = "provenance.";
