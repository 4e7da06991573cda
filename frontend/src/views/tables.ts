/**
 * Tables view: the paper's Table I (reward / penalty, full episode and last half) and the
 * scaffolding of Tables II and III (velocity overshoot / penalty per target and α), computed from
 * the user's finished runs and averaged over seeds, best cell per row highlighted, the paper's
 * numbers beside each cell; every table exportable as CSV.
 */

import { api } from "../api/client";
import { subscribe } from "../api/stream";
import type { Run } from "../api/types";
import { fmtNum, toCsv } from "../lib/format";
import { buildTable1, buildTable2, buildTable3, tableCsvRows, type Table } from "../lib/tables";
import { download, h, mount, throttle } from "../ui/dom";

function cellText(table: Table, stats: Record<string, { mean: number; n: number }>): string {
  return table.metrics.map((m) => (stats[m]?.n ? fmtNum(stats[m].mean) : "–")).join(" / ");
}

function renderTable(id: string, title: string, caption: string, table: Table): HTMLElement {
  const hasSub = table.rows.some((r) => r.sub);
  return h(
    "section",
    { class: "card paper-table", id, dataset: { table: id } },
    h(
      "div",
      { class: "card-head" },
      h("h2", null, title),
      h(
        "button",
        { class: "button", onclick: () => download(`${id}.csv`, toCsv(tableCsvRows(table))) },
        "CSV",
      ),
    ),
    h("p", { class: "muted small" }, caption),
    h(
      "table",
      { class: "data" },
      h(
        "thead",
        null,
        h(
          "tr",
          null,
          h("th", null, id === "table1" ? "task" : "target"),
          hasSub ? h("th", null, "window") : null,
          table.columns.map((c) =>
            h(
              "th",
              { class: "num" },
              c.label,
              h("div", { class: "muted small" }, table.metrics.join(" / ")),
            ),
          ),
        ),
      ),
      h(
        "tbody",
        null,
        table.rows.length
          ? table.rows.map((r) =>
              h(
                "tr",
                { dataset: { row: r.label, window: r.sub ?? "" } },
                h("td", null, r.label),
                hasSub ? h("td", { class: "muted" }, r.sub) : null,
                table.columns.map((c) => {
                  const cell = r.cells[c.id];
                  const n = cell?.runIds.length ?? 0;
                  const std = table.metrics
                    .map((m) => (cell?.stats[m]?.n ? fmtNum(cell.stats[m].std) : "–"))
                    .join(" / ");
                  return h(
                    "td",
                    {
                      class: `num${r.best === c.id ? " best" : ""}`,
                      dataset: {
                        col: c.id,
                        n: String(n),
                        ...Object.fromEntries(
                          table.metrics.map((m) => [
                            m,
                            cell?.stats[m]?.n ? String(cell.stats[m].mean) : "",
                          ]),
                        ),
                      },
                      title: n
                        ? `mean over ${n} run${n > 1 ? "s" : ""} (std ${std}); runs ${cell!.runIds.join(", ")}`
                        : "no finished runs",
                    },
                    h(
                      "div",
                      { class: "ours mono" },
                      cell ? cellText(table, cell.stats) : "–",
                      n ? h("span", { class: "muted small" }, ` n=${n}`) : null,
                    ),
                    cell?.paper
                      ? h(
                          "div",
                          { class: "paper muted small mono", title: "the paper's number" },
                          `paper ${cell.paper.map((v) => fmtNum(v)).join(" / ")}`,
                        )
                      : null,
                  );
                }),
              ),
            )
          : h(
              "tr",
              null,
              h(
                "td",
                { colspan: 2 + table.columns.length, class: "muted empty" },
                "No finished runs for this table yet.",
              ),
            ),
      ),
    ),
  );
}

export function tablesView(root: HTMLElement): () => void {
  const body = h("div", { class: "tables" });
  const info = h("p", { class: "muted" });
  mount(root, h("h1", null, "Tables"), info, body);

  const render = (runs: Run[]) => {
    info.textContent = `From ${runs.length} finished (succeeded) runs; each cell is the mean over the runs (seeds) in it, the latest evaluation of each run (sampled actions). Hover a cell for std and run ids.`;
    mount(
      body,
      renderTable(
        "table1",
        "Table I — control benchmarks",
        "Average per-step reward / penalty (control norm) over the full episode and the last half. Highlighted: lowest penalty of the row.",
        buildTable1(runs),
      ),
      renderTable(
        "table2",
        "Table II — fixed target velocity",
        "Per-step velocity overshoot [m/s] / penalty [W] per target bound, the first 100 ms left out; clipped reward with fixed α, and the constrained agent. Row ∞: unclipped reward (fixed-penalty), whose first number is the actual velocity [m/s]. Highlighted: the α with the smallest |overshoot|.",
        buildTable2(runs),
      ),
      renderTable(
        "table3",
        "Table III — target-conditioned policies",
        "Per-step velocity overshoot [m/s] / penalty [W] of conditional policies at each evaluated target, the first 100 ms left out. Highlighted: the α with the smallest |overshoot|.",
        buildTable3(runs),
      ),
    );
  };

  const load = async () => {
    try {
      render((await api.listRuns({ status: "succeeded" }, 10_000)).data);
    } catch (e) {
      mount(body, h("div", { class: "error" }, `Could not load runs: ${(e as Error).message}`));
    }
  };
  void load();
  const refresh = throttle(() => void load(), 1000);
  const close = subscribe("/api/stream", { status: refresh, reconnected: refresh });
  return () => {
    close();
    refresh.cancel();
  };
}
