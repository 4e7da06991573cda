/**
 * Compare view: the selected runs' curves overlaid, one chart per chosen metric; grouped by
 * any params (method, alpha, target …) each group is drawn as its mean with a band across its runs
 * (seeds): ± std, ± standard error or the 95 % CI (`band=`), and a table gives each group's
 * latest values as mean ± std. Parallel coordinates (params that vary → the charts' metrics) brush
 * the runs down: the table, the params diff and the charts then show the runs kept.
 */

import { api } from "../api/client";
import { subscribe } from "../api/stream";
import type { Run } from "../api/types";
import { ChartGroup, forLog, type Columns, type LineSpec } from "../charts/timeseries";
import { color } from "../charts/theme";
import { paramsDiff } from "../lib/params-diff";
import { brushed, buildAxes, type Brushes } from "../lib/parallel";
import { parallelChart } from "../charts/parallel";
import {
  BAND_KINDS,
  aggregateSeeds,
  bandHalfWidth,
  meanStd,
  type BandKind,
} from "../lib/aggregate";
import { CurveSet, chartColumns, positiveX } from "../lib/curves";
import { pairByStep } from "../lib/xmetric";
import { ema } from "../lib/ema";
import { count, fmtNum } from "../lib/format";
import {
  HEADLINE_KEYS,
  groupLabel,
  latest,
  runLabel,
  summaryKeys,
  varyingParams,
} from "../lib/runs";
import { setQuery, type RouteContext } from "../router";
import { chartControls, readChartState, writeChartState } from "../ui/controls";
import { h, mount, throttle } from "../ui/dom";
import { getSelection } from "../ui/selection";
import uPlot from "uplot";

/**
 * Views a user picks by name: the charts of the paper's Fig. 4 (constrained-global against
 * constrained on one fixed target), each its metric keys and x axis.
 */
export const VIEW_PRESETS: Record<string, { label: string; keys: string[]; xMetric: string | null }> = {
  "fig4a": { label: "Fig. 4a: velocity over training", keys: ["eval/sampled/velocity"], xMetric: null },
  "fig4b": {
    label: "Fig. 4b: reward against penalty",
    keys: ["eval/sampled/velocity"],
    xMetric: "eval/sampled/penalty_settled",
  },
  "fig4c": {
    label: "Fig. 4c: λ (global) against λ(s) mean ± std",
    keys: ["lagrange/lambda_mean", "lagrange/lambda_std"],
    xMetric: null,
  },
}; // prettier-ignore

/** Up to this many groups (curves) per chart, each is drawn over its faint unsmoothed curve. */
const RAW_CURVES_MAX_GROUPS = 10;

interface Group {
  label: string;
  runs: Run[];
}

/** Runs split into groups by the values of `params` (one group per run when none). */
export function groupRuns(runs: readonly Run[], params: readonly string[]): Group[] {
  const m = new Map<string, Run[]>();
  for (const r of runs) {
    // Without params every run is its own group, even when two share a name.
    const k = params.length ? groupLabel(r, params) : `#${r.id}`;
    if (!m.has(k)) m.set(k, []);
    m.get(k)!.push(r);
  }
  return [...m.entries()].map(([k, rs]) => ({
    label: params.length ? k : `#${rs[0].id} ${runLabel(rs[0])}`.replace(/^(#\d+) #\d+/, "$1"),
    runs: rs,
  }));
}

export function compareView(root: HTMLElement, { query }: RouteContext): () => void {
  const ids = (query.get("ids") ?? getSelection().join(","))
    .split(",")
    .map(Number)
    .filter((n) => Number.isInteger(n) && n > 0);
  const st = readChartState(query);
  let groupBy = (query.get("group") ?? "").split(",").filter(Boolean);
  let bandKind: BandKind = (query.get("band") ?? "std") in BAND_KINDS ? (query.get("band") as BandKind) : "std"; // prettier-ignore
  let keys = (query.get("keys") ?? "").split(",").filter(Boolean);
  let runs: Run[] = [];
  const brushes: Brushes = new Map();
  let kept: Set<number> | null = null; // run ids inside the parallel coordinates' brushes
  const shown = () => (kept ? runs.filter((r) => kept!.has(r.id)) : runs);
  const curves = new Map<number, CurveSet>();
  let charts = new ChartGroup();

  const syncUrl = () => {
    const q = new URLSearchParams(location.search);
    q.set("ids", ids.join(","));
    keys.length ? q.set("keys", keys.join(",")) : q.delete("keys");
    groupBy.length ? q.set("group", groupBy.join(",")) : q.delete("group");
    bandKind !== "std" ? q.set("band", bandKind) : q.delete("band");
    setQuery(q);
  };

  const header = h("div", { class: "toolbar" });
  const controls = h("span");
  const renderControls = () =>
    mount(
      controls,
      chartControls(
        st,
        (what) =>
          what === "x" && st.xMetric && !curvesHave(st.xMetric)
            ? void loadSeries()
            : renderCharts(),
        summaryKeys(runs),
      ),
    );
  const curvesHave = (key: string) => [...curves.values()].some((c) => c.has(key));
  const summary = h("section", { class: "card" });
  const diffCard = h("section", { class: "card params-diff" });
  const parallelCard = h("section", { class: "card parallel-card" });
  const chartsEl = h("div", { class: "chart-grid wide" });
  const error = h("div", { class: "error", hidden: true });
  mount(
    root,
    h("h1", null, "Compare"),
    error,
    header,
    h("div", { class: "toolbar" }, controls),
    summary,
    parallelCard,
    diffCard,
    chartsEl,
  );

  if (!ids.length) {
    mount(
      root,
      h("h1", null, "Compare"),
      h(
        "p",
        { class: "muted empty" },
        "Select runs in the ",
        h("a", { href: "/runs" }, "Runs"),
        " table, then press Compare.",
      ),
    );
    return () => undefined;
  }

  const renderHeader = () => {
    const options = [
      "task",
      "method",
      "seed",
      ...varyingParams(runs).filter((p) => !["task", "method", "seed"].includes(p)),
    ];
    const allKeys = summaryKeys(runs);
    const keyInput = h("input", {
      list: "compare-keys",
      name: "add-key",
      placeholder: "add a metric chart…",
      onchange: (e: Event) => {
        const v = (e.target as HTMLInputElement).value.trim();
        if (v && !keys.includes(v)) keys = [...keys, v];
        (e.target as HTMLInputElement).value = "";
        syncUrl();
        void loadSeries();
      },
    });
    mount(
      header,
      h(
        "label",
        null,
        "group by ",
        h(
          "select",
          {
            name: "group",
            multiple: false,
            onchange: (e: Event) => {
              const v = (e.target as HTMLSelectElement).value;
              groupBy = v ? v.split("+") : [];
              syncUrl();
              renderAll();
            },
          },
          h("option", { value: "" }, "none (each run)"),
          options.map((o) => h("option", { value: o, selected: groupBy.join("+") === o }, o)),
          // The usual seed-band grouping: everything that is not the seed.
          options.includes("method") && varyingParams(runs).length
            ? h(
                "option",
                {
                  value: [
                    "method",
                    ...varyingParams(runs).filter((p) => p !== "seed" && p !== "method"),
                  ].join("+"),
                  selected: groupBy.length > 1,
                },
                "all but seed",
              )
            : null,
        ),
      ),
      h(
        "label",
        { title: "what the band around each group's mean shows" },
        "band ",
        h(
          "select",
          {
            name: "band",
            onchange: (e: Event) => {
              bandKind = (e.target as HTMLSelectElement).value as BandKind;
              syncUrl();
              renderCharts();
            },
          },
          Object.entries(BAND_KINDS).map(([k, label]) =>
            h("option", { value: k, selected: k === bandKind }, label),
          ),
        ),
      ),
      h(
        "span",
        { class: "chips" },
        keys.map((k) =>
          h(
            "span",
            { class: "chip" },
            k,
            h(
              "button",
              {
                class: "chip-x",
                title: `remove ${k}`,
                onclick: () => {
                  keys = keys.filter((x) => x !== k);
                  syncUrl();
                  renderAll();
                },
              },
              "×",
            ),
          ),
        ),
      ),
      keyInput,
      h(
        "select",
        {
          name: "view",
          "aria-label": "view preset",
          title: "a named set of charts (the paper's figures)",
          onchange: (e: Event) => {
            const v = VIEW_PRESETS[(e.target as HTMLSelectElement).value];
            if (!v) return;
            keys = [...v.keys];
            st.xMetric = v.xMetric;
            writeChartState(st);
            syncUrl();
            void loadSeries();
          },
        },
        h("option", { value: "" }, "views…"),
        Object.entries(VIEW_PRESETS).map(([k, v]) => h("option", { value: k }, v.label)),
      ),
      h(
        "datalist",
        { id: "compare-keys" },
        allKeys.map((k) => h("option", { value: k })),
      ),
      h(
        "span",
        { class: "muted small" },
        `${count(runs.length, "run")}: `,
        runs.map((r, i) => [i ? ", " : "", h("a", { href: `/runs/${r.id}` }, `#${r.id}`)]),
      ),
    );
  };

  const renderSummary = () => {
    const groups = groupRuns(shown(), groupBy);
    mount(
      summary,
      h("h2", null, groupBy.length ? `Groups by ${groupBy.join(", ")}` : "Runs"),
      h(
        "table",
        { class: "data compare-table" },
        h(
          "thead",
          null,
          h(
            "tr",
            null,
            h("th", null, "group"),
            h("th", { class: "num" }, "runs"),
            keys.map((k) =>
              h("th", { class: "num", title: "latest value: mean ± std across the group" }, k),
            ),
          ),
        ),
        h(
          "tbody",
          null,
          groups.map((g, gi) =>
            h(
              "tr",
              { dataset: { group: g.label } },
              h(
                "td",
                null,
                h("span", { class: "swatch", style: { background: color(gi) } }),
                g.label,
              ),
              h("td", { class: "num" }, String(g.runs.length)),
              keys.map((k) => {
                const s = meanStd(g.runs.map((r) => latest(r, k)));
                return h(
                  "td",
                  {
                    class: "num mono",
                    dataset: { key: k, mean: String(s.mean), std: String(s.std), n: String(s.n) },
                  },
                  s.n
                    ? g.runs.length > 1
                      ? `${fmtNum(s.mean)} ± ${fmtNum(s.std)}`
                      : fmtNum(s.mean)
                    : "–",
                );
              }),
            ),
          ),
        ),
      ),
    );
  };

  const chartData = (
    key: string,
  ): {
    lines: LineSpec[];
    data: Columns;
    bands: { upper: number; lower: number; color: string }[];
  } => {
    const groups = groupRuns(shown(), groupBy);
    const tables: uPlot.AlignedData[] = [];
    const lines: LineSpec[] = [];
    const bands: { upper: number; lower: number; color: string }[] = [];
    // The unsmoothed curve goes faint behind its EMA, as on the run page, so the chart's last
    // point can be read against the table's latest value; with many groups it would be clutter.
    const withRaw = st.smooth > 0 && groups.length <= RAW_CURVES_MAX_GROUPS;
    if (st.xMetric) {
      // Against another metric each run is its own line: runs' x values differ, so there is
      // no common x to average seeds over.
      groups.forEach((g, gi) =>
        g.runs.forEach((r) => {
          const cs = curves.get(r.id);
          if (!cs) return;
          const c = pairByStep(cs.get(key, "step"), cs.get(st.xMetric!, "step"), st.logX);
          if (!c.x.length) return;
          tables.push([c.x, forLog(c.y, st.logY)]);
          lines.push({
            label: g.runs.length > 1 ? `${g.label} #${r.id}` : g.label,
            color: color(gi),
          });
        }),
      );
      const data = (tables.length ? uPlot.join(tables) : [[]]) as unknown as Columns;
      return { lines, data, bands };
    }
    groups.forEach((g, gi) => {
      const c = color(gi);
      const cs = g.runs
        .map((r) => positiveX(curves.get(r.id)?.along(key, st.x) ?? { x: [], y: [] }, st.logX))
        .filter((cv) => cv.x.length);
      if (!cs.length) return;
      if (!groupBy.length || cs.length === 1) {
        const [x, raw, smoothed] = chartColumns(cs[0], st.smooth, st.logY);
        tables.push(withRaw ? [x, raw, smoothed] : [x, smoothed]);
        if (withRaw) lines.push({ label: `${g.label} raw`, color: c, faint: true, legend: false });
        lines.push({ label: g.label, color: c });
        return;
      }
      const band = aggregateSeeds(cs.map((cv) => ({ x: cv.x, y: forLog(cv.y, st.logY) })));
      if (withRaw) {
        tables.push([band.x, band.mean]);
        lines.push({ label: `${g.label} raw mean`, color: c, faint: true, legend: false });
      }
      const mean = ema(band.mean, st.smooth);
      const sd = ema(bandHalfWidth(band, bandKind), st.smooth);
      const lo = mean.map((m, i) => (m === null || sd[i] === null ? null : m - (sd[i] as number)));
      const hi = mean.map((m, i) => (m === null || sd[i] === null ? null : m + (sd[i] as number)));
      const base = lines.length + 1;
      tables.push([band.x, mean, hi, lo]);
      lines.push(
        { label: `${g.label} (n=${cs.length})`, color: c },
        { label: `+${bandKind}`, color: c, width: 0, legend: false },
        { label: `−${bandKind}`, color: c, width: 0, legend: false },
      );
      bands.push({ upper: base + 1, lower: base + 2, color: c });
    });
    const data = (tables.length ? uPlot.join(tables) : [[]]) as unknown as Columns;
    return { lines, data, bands };
  };

  const renderCharts = () => {
    charts.destroy();
    charts = new ChartGroup();
    mount(chartsEl);
    for (const key of keys) {
      const { lines, data, bands } = chartData(key);
      const el = h("div", { class: "chart-el" });
      const points = shown().reduce((n, r) => n + (curves.get(r.id)?.count(key) ?? 0), 0);
      chartsEl.append(
        h(
          "div",
          {
            class: "chart-card",
            dataset: { key, points: String(points), bands: String(bands.length) },
          },
          el,
        ),
      );
      if (!lines.length) {
        el.append(h("p", { class: "muted" }, `${key}: no points yet`));
        continue;
      }
      charts.add(
        el,
        {
          title: st.xMetric ? `${key} against ${st.xMetric}` : key,
          xTime: !st.xMetric && st.x === "wall_time",
          xLabel: st.xMetric ?? undefined,
          spanGaps: Boolean(st.xMetric),
          logY: st.logY,
          logX: st.logX,
          height: 260,
          lines,
          bands,
        },
        data,
      );
    }
  };

  // What sets the runs apart (lib/params-diff.ts): only the params that differ, runs as columns,
  // a value unlike the first run's highlighted.
  const renderDiff = () => {
    const visible = shown();
    const d = paramsDiff(visible);
    diffCard.hidden = visible.length < 2;
    mount(
      diffCard,
      h("h2", null, "Params that differ"),
      d.rows.length
        ? h(
            "div",
            { class: "kv-scroll" },
            h(
              "table",
              { class: "data" },
              h(
                "thead",
                null,
                h(
                  "tr",
                  null,
                  h("th", null, "param"),
                  visible.map((r) => h("th", null, h("a", { href: `/runs/${r.id}` }, `#${r.id}`))),
                ),
              ),
              h(
                "tbody",
                null,
                d.rows.map((row) =>
                  h(
                    "tr",
                    { dataset: { param: row.key } },
                    h("th", null, row.key),
                    row.values.map((v, i) =>
                      h("td", { class: row.differsFromFirst[i] ? "mono differs" : "mono" }, v),
                    ),
                  ),
                ),
              ),
            ),
          )
        : h("p", { class: "muted" }, "The runs share every param."),
      h("p", { class: "muted small" }, `${d.same} params are the same in every run.`),
    );
  };

  // Params that vary → the charts' metrics; a brush keeps runs for the table, diff and charts.
  const renderParallel = () => {
    const params = varyingParams(runs).filter((p) => p !== "seed" || groupBy.length === 0);
    const axes = buildAxes(runs, params, keys);
    parallelCard.hidden = runs.length < 2 || axes.length < 2;
    if (parallelCard.hidden) {
      brushes.clear(); // a brush nobody can see or clear must not filter the page
      kept = null;
      return;
    }
    for (const id of [...brushes.keys()]) if (!axes.some((a) => a.id === id)) brushes.delete(id);
    // new values (a live refresh) can move runs in or out of a brush
    kept = brushes.size
      ? new Set(brushed(axes, brushes, runs.length).map((i) => runs[i].id))
      : null;
    const groups = groupRuns(runs, groupBy);
    const colorOf = new Map<number, string>();
    groups.forEach((g, gi) => g.runs.forEach((r) => colorOf.set(r.id, color(gi))));
    const status = h("span", { class: "muted small pc-status" });
    const say = () => {
      status.textContent = kept
        ? `${kept.size} of ${runs.length} runs kept by the brushes`
        : "drag along an axis to keep a range; click it to clear";
    };
    const el = h("div", { class: "parallel-el" });
    mount(
      parallelCard,
      h("h2", null, "Parallel coordinates"),
      status,
      h("button", { type: "button", name: "clear-brushes", class: "button", onclick: () => {
        brushes.clear();
        kept = null;
        renderAll();
      } }, "Clear"), // prettier-ignore
      el,
    );
    say();
    parallelChart(el, {
      axes,
      lines: runs.map((r) => ({
        color: colorOf.get(r.id) ?? color(0),
        label: `#${r.id} ${runLabel(r)}`,
      })),
      brushes,
      changed: (idx) => {
        kept = brushes.size ? new Set(idx.map((i) => runs[i].id)) : null;
        say();
        renderSummary();
        renderDiff();
        renderCharts();
      },
    });
  };

  const renderAll = () => {
    renderControls();
    renderHeader();
    renderParallel(); // first: it settles which runs the brushes keep
    renderSummary();
    renderDiff();
    renderCharts();
  };

  /**
   * Points worth fetching per curve: about one per pixel of a chart's width (the grid's columns
   * are at least 560 px). More are not drawn apart, and with 50 runs × 4 metrics the payload,
   * not the drawing, is what a first render waits for.
   */
  const pointsPerChart = () => {
    const w = chartsEl.clientWidth || 1200;
    const perChart = w / Math.max(1, Math.floor((w + 10) / (560 + 10)));
    return Math.min(Math.max(Math.round(perChart), 200), 1000);
  };

  const fetchSeries = () =>
    api.metrics(ids, {
      keys: st.xMetric && !keys.includes(st.xMetric) ? [...keys, st.xMetric] : keys,
      max_points: pointsPerChart(),
    });

  const loadSeries = async (pending?: ReturnType<typeof fetchSeries>) => {
    if (!keys.length) return renderAll();
    try {
      const res = await (pending ?? fetchSeries());
      for (const [rid, series] of Object.entries(res.runs)) {
        const cs = new CurveSet();
        cs.add(series);
        curves.set(Number(rid), cs);
      }
    } catch (e) {
      error.hidden = false;
      error.textContent = `Could not load metrics: ${(e as Error).message}`;
    }
    renderAll();
  };

  const load = async () => {
    // With the metric keys in the URL the series need nothing from the runs: both requests go
    // out at once (a shared link or a refresh then waits for the slower one, not for the sum).
    const early = keys.length ? fetchSeries() : null;
    early?.catch(() => undefined); // awaited below, unless the runs request fails first
    // One request for every selected run (the run_ids filter), in the order they were selected.
    let page: Run[];
    try {
      page = (await api.listRuns({ run_ids: ids }, Math.max(ids.length, 1))).data;
    } catch (e) {
      error.hidden = false;
      error.textContent = `Could not load runs: ${(e as Error).message}`;
      return;
    }
    const byId = new Map(page.map((r) => [r.id, r]));
    runs = ids.flatMap((i) => (byId.has(i) ? [byId.get(i)!] : []));
    const missing = ids.filter((i) => !byId.has(i));
    error.hidden = !missing.length;
    error.textContent = missing.length ? `Runs not found: ${missing.join(", ")}` : "";
    if (!keys.length) {
      const present = summaryKeys(runs);
      keys = [HEADLINE_KEYS.reward, HEADLINE_KEYS.penalty]
        .map((c) => c.find((k) => present.includes(k)))
        .filter((k): k is string => !!k);
      if (!keys.length) keys = present.slice(0, 2);
    }
    if (
      !groupBy.length &&
      query.get("group") === null &&
      new Set(runs.map((r) => groupLabel(r, ["method"]))).size < runs.length
    ) {
      // Several seeds of one setting selected: show the seed band by default.
      groupBy = ["method", ...varyingParams(runs).filter((p) => p !== "seed" && p !== "method")];
    }
    syncUrl();
    await loadSeries(early ?? undefined);
  };

  void load();
  const idSet = new Set(ids);
  const refresh = throttle(() => void load(), 2000);
  const close = subscribe("/api/stream", {
    metrics: (m) => idSet.has(m.run_id) && refresh(),
    status: (s) => idSet.has(s.run_id) && refresh(),
    reconnected: refresh,
  });
  return () => {
    close();
    refresh.cancel();
    charts.destroy();
  };
}
