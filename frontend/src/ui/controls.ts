/**
 * The chart controls shared by Run and Compare: x axis (env steps or wall time), EMA weight,
 * log-scale y. Their state lives in the URL query so a shared link opens the same view.
 */

import type { XAxis } from "../lib/curves";
import { setQuery } from "../router";
import { h } from "./dom";

export interface ChartState {
  x: XAxis;
  smooth: number;
  logY: boolean;
}

export function readChartState(q: URLSearchParams): ChartState {
  const s = Number(q.get("smooth"));
  return {
    x: q.get("x") === "wall_time" ? "wall_time" : "step",
    smooth: q.has("smooth") && Number.isFinite(s) ? Math.min(Math.max(s, 0), 0.99) : 0.6,
    logY: q.get("log") === "1",
  };
}

export function writeChartState(st: ChartState): void {
  const q = new URLSearchParams(location.search);
  st.x === "step" ? q.delete("x") : q.set("x", st.x);
  q.set("smooth", String(st.smooth));
  st.logY ? q.set("log", "1") : q.delete("log");
  setQuery(q);
}

/**
 * The controls bar. `changed(what)` is called after the state changed: "smooth" only needs new
 * data for the charts, "x" and "log" need the charts rebuilt.
 */
export function chartControls(
  st: ChartState,
  changed: (what: "x" | "smooth" | "log") => void,
): HTMLElement {
  const out = h("output", { class: "mono" }, st.smooth.toFixed(2));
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
            st.x = (e.target as HTMLSelectElement).value as XAxis;
            writeChartState(st);
            changed("x");
          },
        },
        h("option", { value: "step", selected: st.x === "step" }, "env steps"),
        h(
          "option",
          { value: "wall_time", selected: st.x === "wall_time" },
          "wall time (since start)",
        ),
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
    h(
      "label",
      { class: "check" },
      h("input", {
        type: "checkbox",
        name: "log",
        checked: st.logY,
        onchange: (e: Event) => {
          st.logY = (e.target as HTMLInputElement).checked;
          writeChartState(st);
          changed("log");
        },
      }),
      "log y",
    ),
    h("span", { class: "muted small" }, "drag to zoom · double-click to reset"),
  );
}
