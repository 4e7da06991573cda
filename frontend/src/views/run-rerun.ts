/**
 * The run page's Rerun card: "open in Rerun" for each recorded evaluation rollout (new tab, or
 * embedded below), the training recording, the live stream's URL while a job streams one, and
 * the λ'(s) heatmaps with a slider over the evaluations they were taken at.
 *
 * Reads GET /api/rerun/runs/{id}/recordings (backend/api/routes/rerun.py); the viewer is the
 * one bundled with the backend's rerun-sdk, so its version always matches the recordings.
 */

import { fmtNum, fmtSteps } from "../lib/format";
import { h, mount } from "../ui/dom";

interface Recording {
  path: string;
  kind: string;
  step: number | null;
  url: string;
  viewer_url: string;
  metadata: Record<string, unknown>;
}

interface HeatmapAxis {
  name: string;
  low: number;
  high: number;
  points: number;
}

interface Heatmap {
  path: string;
  step: number | null;
  url: string;
  metadata: { x?: HeatmapAxis; y?: HeatmapAxis; value?: string; value_range?: [number, number] };
}

interface RunRecordings {
  viewer: string;
  recordings: Recording[];
  heatmaps: Heatmap[];
  live_url: string | null;
  live_viewer_url: string | null;
  pareto_viewer_url: string;
}

export interface RerunCard {
  el: HTMLElement;
  refresh: () => Promise<void>;
}

const axisText = (a?: HeatmapAxis) =>
  a ? `${a.name} ∈ [${fmtNum(a.low)}, ${fmtNum(a.high)}]` : "";

export function rerunCard(runId: number): RerunCard {
  // The embedded viewer lives outside the refreshed part: re-mounting an iframe reloads it.
  const body = h("div");
  const embed = h("div", { class: "rerun-embed" });
  const el = h("section", { class: "card rerun-card", dataset: { card: "rerun" } }, body, embed);
  let heatIndex = -1; // -1: follow the latest heatmap
  let embedded: string | null = null;

  const showEmbed = (url: string | null) => {
    embedded = url;
    mount(
      embed,
      url
        ? h("iframe", {
            src: url,
            title: "Rerun viewer",
            class: "rerun-frame",
            style: "width:100%;height:560px;border:0",
          })
        : null,
    );
  };

  const rolloutRow = (r: Recording) =>
    h(
      "tr",
      { dataset: { recording: r.path } },
      h(
        "td",
        null,
        r.kind === "rerun-training"
          ? "training"
          : `eval @ ${r.step !== null ? fmtSteps(r.step) : "?"}`,
      ),
      h(
        "td",
        { class: "muted small num" },
        r.metadata.reward !== undefined
          ? `reward ${fmtNum(Number(r.metadata.reward))} · penalty ${fmtNum(Number(r.metadata.penalty))}`
          : "",
      ),
      h(
        "td",
        null,
        h(
          "a",
          {
            class: "button",
            href: r.viewer_url,
            target: "_blank",
            rel: "noopener",
            dataset: { open: "rerun" },
          },
          "open in Rerun",
        ),
        " ",
        h(
          "button",
          {
            type: "button",
            class: "button",
            onclick: () => showEmbed(embedded === r.viewer_url ? null : r.viewer_url),
          },
          "embed",
        ),
      ),
    );

  const heatmapBlock = (maps: Heatmap[]) => {
    if (!maps.length) return null;
    const i = heatIndex < 0 || heatIndex >= maps.length ? maps.length - 1 : heatIndex;
    const m = maps[i];
    const img = h("img", {
      src: m.url,
      alt: `λ'(s) heatmap at step ${m.step}`,
      class: "heatmap-img",
      style: "width:100%;max-width:360px;image-rendering:pixelated",
    });
    const label = h(
      "div",
      { class: "muted small", dataset: { heatmapStep: String(m.step ?? "") } },
      `λ'(s) at env step ${m.step !== null ? fmtSteps(m.step) : "?"} (${i + 1}/${maps.length})`,
    );
    const slider = h("input", {
      type: "range",
      min: "0",
      max: String(maps.length - 1),
      step: "1",
      value: String(i),
      name: "heatmap-step",
      "aria-label": "evaluation step of the λ heatmap",
      oninput: (e: Event) => {
        heatIndex = Number((e.target as HTMLInputElement).value);
        const n = maps[heatIndex];
        img.src = n.url;
        label.dataset.heatmapStep = String(n.step ?? "");
        label.textContent = `λ'(s) at env step ${n.step !== null ? fmtSteps(n.step) : "?"} (${heatIndex + 1}/${maps.length})`;
      },
    });
    const md = m.metadata;
    const range = md.value_range
      ? ` ∈ [${fmtNum(md.value_range[0])}, ${fmtNum(md.value_range[1])}], viridis`
      : "";
    return h(
      "div",
      { class: "rerun-heatmap" },
      h("h3", null, "λ'(s) heatmap"),
      label,
      slider,
      img,
      h("div", { class: "muted small" }, `x: ${axisText(md.x)} · y (up): ${axisText(md.y)}`),
      h("div", { class: "muted small" }, `colour: ${md.value ?? "λ'"}${range}`),
    );
  };

  const refresh = async () => {
    let data: RunRecordings;
    try {
      const res = await fetch(`/api/rerun/runs/${runId}/recordings`);
      if (!res.ok) return; // the run view reports a missing run itself
      data = (await res.json()) as RunRecordings;
    } catch {
      return;
    }
    const rows = data.recordings.map(rolloutRow);
    mount(
      body,
      h("h2", null, "Rerun"),
      data.live_viewer_url
        ? h(
            "p",
            { dataset: { live: data.live_url ?? "" } },
            "live stream: ",
            h("code", null, data.live_url),
            " ",
            h(
              "a",
              { class: "button", href: data.live_viewer_url, target: "_blank", rel: "noopener" },
              "open live",
            ),
          )
        : null,
      rows.length
        ? h("div", { class: "kv-scroll" }, h("table", { class: "kv rerun-recordings" }, rows))
        : h("p", { class: "muted" }, "No recordings yet (train with --record-rollouts)."),
      heatmapBlock(data.heatmaps),
      h(
        "p",
        null,
        h(
          "a",
          {
            class: "button",
            href: data.pareto_viewer_url,
            target: "_blank",
            rel: "noopener",
            dataset: { open: "pareto" },
          },
          "Pareto plot of this experiment in Rerun",
        ),
      ),
    );
    if (
      embedded &&
      !data.recordings.some((r) => r.viewer_url === embedded) &&
      embedded !== data.live_viewer_url
    )
      showEmbed(null);
  };

  return { el, refresh };
}
