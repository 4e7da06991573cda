/**
 * The chart controls shared by Run and Compare: x axis (env steps, wall time or, in Compare, any
 * metric), EMA weight, log-scale x and y. Their state lives in the URL query so a shared link
 * opens the same view.
 */

import type { XAxis } from "../lib/curves";
import { setQuery } from "../router";
import { h } from "./dom";

export interface ChartState {
  x: XAxis;
  /** a metric key as the x axis instead of `x` (Compare), or null */
  xMetric: string | null;
  smooth: number;
  logY: boolean;
  logX: boolean;
}

const METRIC_PREFIX = "metric:";

export function readChartState(q: URLSearchParams): ChartState {
  const s = Number(q.get("smooth"));
  return {
    x: q.get("x") === "wall_time" ? "wall_time" : "step",
    xMetric: q.get("xkey") || null,
    smooth: q.has("smooth") && Number.isFinite(s) ? Math.min(Math.max(s, 0), 0.99) : 0.6,
    logY: q.get("log") === "1",
    logX: q.get("logx") === "1",
  };
}

export function writeChartState(st: ChartState): void {
  const q = new URLSearchParams(location.search);
  st.x === "step" ? q.delete("x") : q.set("x", st.x);
  q.set("smooth", String(st.smooth));
  st.logY ? q.set("log", "1") : q.delete("log");
  st.logX ? q.set("logx", "1") : q.delete("logx");
  st.xMetric ? q.set("xkey", st.xMetric) : q.delete("xkey");
  setQuery(q);
}

/**
 * The controls bar. `changed(what)` is called after the state changed: "smooth" only needs new
 * data for the charts, "x" and "log" need the charts rebuilt. With `metricKeys` the x axis can
 * also be any of those metrics (Compare).
 */
export function chartControls(
  st: ChartState,
  changed: (what: "x" | "smooth" | "log") => void,
  metricKeys?: readonly string[],
): HTMLElement {
  const out = h("output", { class: "mono" }, st.smooth.toFixed(2));
  const logBox = (name: string, label: string, field: "logX" | "logY") =>
    h(
      "label",
      { class: "check" },
      h("input", {
        type: "checkbox",
        name,
        checked: st[field],
        onchange: (e: Event) => {
          st[field] = (e.target as HTMLInputElement).checked;
          writeChartState(st);
          changed("log");
        },
      }),
      label,
    );
  return h(
    "div",
    { class: "controls" },
    h(
      "label",
      null,
      "x axis ",
      h(
        "select",
        {
          name: "x",
          onchange: (e: Event) => {
            const v = (e.target as HTMLSelectElement).value;
            if (v.startsWith(METRIC_PREFIX)) {
              st.xMetric = v.slice(METRIC_PREFIX.length);
            } else {
              st.xMetric = null;
              st.x = v as XAxis;
            }
            writeChartState(st);
            changed("x");
          },
        },
        h("option", { value: "step", selected: !st.xMetric && st.x === "step" }, "env steps"),
        h(
          "option",
          { value: "wall_time", selected: !st.xMetric && st.x === "wall_time" },
          "wall time (since start)",
        ),
        metricKeys
          ? h(
              "optgroup",
              { label: "a metric (paired by step)" },
              metricKeys.map((k) =>
                h("option", { value: METRIC_PREFIX + k, selected: st.xMetric === k }, k),
              ),
            )
          : null,
      ),
    ),
    h(
      "label",
      { title: "exponential moving average weight; the raw curve stays faint behind" },
      "smoothing ",
      h("input", {
        type: "range",
        name: "smooth",
        min: "0",
        max: "0.99",
        step: "0.01",
        value: String(st.smooth),
        oninput: (e: Event) => {
          st.smooth = Number((e.target as HTMLInputElement).value);
          out.textContent = st.smooth.toFixed(2);
          writeChartState(st);
          changed("smooth");
        },
      }),
      out,
    ),
    logBox("log", "log y", "logY"),
    logBox("logx", "log x", "logX"),
    h("span", { class: "muted small" }, "drag to zoom · double-click to reset"),
  );
}
