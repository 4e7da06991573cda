/**
 * Pareto view: one point per run — its latest evaluation's average per-step penalty (x) against
 * its reward or |velocity overshoot| (y) — coloured by method and α, with the non-dominated
 * frontier drawn. Hover shows the run, click opens it; new evaluations move points live.
 */

import type uPlot from "uplot";
import { api } from "../api/client";
import { subscribe } from "../api/stream";
import type { Run } from "../api/types";
import { scatterChart, type ScatterPoint } from "../charts/scatter";
import { color } from "../charts/theme";
import { fmtNum } from "../lib/format";
import { paretoFrontier } from "../lib/pareto";
import { HEADLINE_KEYS, latest, paramOf, paramText, runLabel } from "../lib/runs";
import { navigate, setQuery, type RouteContext } from "../router";
import { h, mount, throttle } from "../ui/dom";

type YAxis = "reward" | "overshoot";

/** The colour group of a run: its method, and α where it has one. */
export function paretoGroup(run: Run): string {
  const a = paramOf(run, "alpha");
  return `${run.method ?? "?"}${a !== null && a !== "" ? ` α=${paramText(a)}` : ""}`;
}

export function paretoView(root: HTMLElement, { query }: RouteContext): () => void {
  let task = query.get("task") ?? "";
  let yAxis: YAxis = query.get("y") === "overshoot" ? "overshoot" : "reward";
  let logX = query.get("logx") === "1";
  let runs: Run[] = [];
  let chart: uPlot | undefined;

  const toolbar = h("div", { class: "toolbar" });
  const plotEl = h("div", { class: "pareto-plot" });
  const tip = h("div", { class: "tooltip", hidden: true });
  const tableEl = h("section", { class: "card" });
  const wrap = h("div", { class: "pareto-wrap" }, plotEl, tip);
  mount(
    root,
    h("h1", null, "Pareto: penalty vs ", yAxis === "reward" ? "reward" : "|overshoot|"),
    toolbar,
    wrap,
    tableEl,
  );

  const syncUrl = () => {
    const q = new URLSearchParams();
    if (task) q.set("task", task);
    if (yAxis !== "reward") q.set("y", yAxis);
    if (logX) q.set("logx", "1");
    setQuery(q);
  };

  const yOf = (r: Run) => {
    if (yAxis === "reward") return latest(r, HEADLINE_KEYS.reward);
    const o = latest(r, HEADLINE_KEYS.overshoot);
    return o === undefined ? undefined : Math.abs(o);
  };

  const render = () => {
    const tasks = [
      ...new Set(
        runs.filter((r) => latest(r, HEADLINE_KEYS.penalty) !== undefined).map((r) => r.task ?? ""),
      ),
    ].sort();
    if (!task || !tasks.includes(task)) task = tasks[0] ?? "";
    syncUrl();
    mount(
      toolbar,
      h(
        "label",
        null,
        "task ",
        h(
          "select",
          {
            name: "task",
            onchange: (e: Event) => {
              task = (e.target as HTMLSelectElement).value;
              render();
            },
          },
          tasks.map((t) => h("option", { value: t, selected: t === task }, t || "(no task)")),
        ),
      ),
      h(
        "label",
        null,
        "y ",
        h(
          "select",
          {
            name: "y",
            onchange: (e: Event) => {
              yAxis = (e.target as HTMLSelectElement).value as YAxis;
              render();
            },
          },
          h(
            "option",
            { value: "reward", selected: yAxis === "reward" },
            "eval reward (higher is better)",
          ),
          h(
            "option",
            { value: "overshoot", selected: yAxis === "overshoot" },
            "|velocity overshoot| (lower is better)",
          ),
        ),
      ),
      h(
        "label",
        { class: "check" },
        h("input", {
          type: "checkbox",
          name: "logx",
          checked: logX,
          onchange: (e: Event) => {
            logX = (e.target as HTMLInputElement).checked;
            render();
          },
        }),
        "log x",
      ),
      h(
        "span",
        { class: "muted small" },
        "latest evaluation of each run · hover for details · click to open",
      ),
    );
    root.querySelector("h1")!.textContent =
      `Pareto: penalty vs ${yAxis === "reward" ? "reward" : "|overshoot|"}`;

    const shown = runs.filter((r) => (r.task ?? "") === task);
    const groups = [...new Set(shown.map(paretoGroup))].sort();
    const byId = new Map(shown.map((r) => [r.id, r]));
    const points: ScatterPoint[] = [];
    for (const r of shown) {
      const x = latest(r, HEADLINE_KEYS.penalty);
      const y = yOf(r);
      if (x === undefined || y === undefined) continue;
      points.push({ x, y, group: groups.indexOf(paretoGroup(r)), id: r.id });
    }
    const frontier = paretoFrontier(points, yAxis === "overshoot");
    const onFront = new Set(frontier.map((i) => points[i].id));
    chart?.destroy();
    chart = undefined;
    plotEl.replaceChildren();
    if (!points.length) {
      plotEl.append(
        h(
          "p",
          { class: "muted empty" },
          "No evaluated runs yet: points appear as evaluations (eval/reward, eval/penalty) land.",
        ),
      );
    } else {
      chart = scatterChart(plotEl, {
        points,
        groups: groups.map((g, i) => ({ label: g, color: color(i) })),
        frontier,
        xLabel: "average penalty per step",
        yLabel: yAxis === "reward" ? "average reward per step" : "|velocity overshoot|",
        logX,
        hover: (p, left, top) => {
          if (!p) return void (tip.hidden = true);
          const r = byId.get(p.id)!;
          tip.hidden = false;
          mount(
            tip,
            h("strong", null, `#${r.id} ${runLabel(r)}`),
            h("br"),
            paretoGroup(r),
            r.seed !== null ? ` · seed ${r.seed}` : "",
            ` · ${r.status}`,
            h("br"),
            `penalty ${fmtNum(p.x)} · ${yAxis} ${fmtNum(p.y)}`,
            onFront.has(r.id) ? h("div", { class: "muted small" }, "on the frontier") : null,
          );
          tip.style.left = `${left + 12}px`;
          tip.style.top = `${top + 12}px`;
        },
        click: (p) => navigate(`/runs/${p.id}`),
      });
      // Handle for the browser tests, which hover and click points at their pixel position.
      (plotEl as HTMLElement & { uplot?: uPlot }).uplot = chart;
    }
    const rows = points.slice().sort((a, b) => a.x - b.x);
    mount(
      tableEl,
      h("h2", null, `${points.length} runs, ${frontier.length} on the frontier`),
      h(
        "table",
        { class: "data pareto-table" },
        h(
          "thead",
          null,
          h(
            "tr",
            null,
            ["run", "method / α", "seed", "status", "penalty", yAxis, "frontier"].map((c, i) =>
              h("th", { class: i >= 4 && i < 6 ? "num" : "" }, c),
            ),
          ),
        ),
        h(
          "tbody",
          null,
          rows.map((p) => {
            const r = byId.get(p.id)!;
            return h(
              "tr",
              { dataset: { runId: String(r.id) }, class: onFront.has(r.id) ? "frontier" : "" },
              h("td", null, h("a", { href: `/runs/${r.id}` }, `#${r.id} ${runLabel(r)}`)),
              h(
                "td",
                null,
                h("span", { class: "swatch", style: { background: color(p.group) } }),
                paretoGroup(r),
              ),
              h("td", null, paramText(r.seed)),
              h("td", null, r.status),
              h("td", { class: "num mono", dataset: { value: String(p.x) } }, fmtNum(p.x)),
              h("td", { class: "num mono", dataset: { value: String(p.y) } }, fmtNum(p.y)),
              h("td", null, onFront.has(r.id) ? "✓" : ""),
            );
          }),
        ),
      ),
    );
  };

  const load = async () => {
    try {
      runs = (await api.listRuns({}, 10_000)).data;
    } catch (e) {
      mount(plotEl, h("div", { class: "error" }, `Could not load runs: ${(e as Error).message}`));
      return;
    }
    render();
  };
  void load();
  // An evaluation writes eval/ keys; a refetch of the summaries then moves the point.
  const refresh = throttle(() => void load(), 500);
  const close = subscribe("/api/stream", {
    metrics: (m) => Object.keys(m.series).some((k) => k.startsWith("eval/")) && refresh(),
    status: refresh,
    reconnected: refresh,
  });
  const onResize = throttle(render, 300);
  window.addEventListener("resize", onResize);
  return () => {
    close();
    refresh.cancel();
    window.removeEventListener("resize", onResize);
    chart?.destroy();
  };
}
