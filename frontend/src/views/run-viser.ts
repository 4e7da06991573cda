/**
 * The run page's viser card: start a viser viewer for this run (live policy with a target
 * slider, or replay of the latest recorded rollout), then open it in a new tab or embed it.
 *
 * Talks to POST/GET/DELETE /api/viewers (backend/api/routes/viewers.py). The viewer is a
 * separate process on its own loopback port; starting one takes a few seconds (torch import).
 */

import { CLIENT_HEADERS } from "../api/client";
import { h, mount } from "../ui/dom";

interface ViewerInfo {
  id: number;
  run_id: number;
  mode: string;
  url: string;
  ready: boolean;
}

export interface ViserCard {
  el: HTMLElement;
}

async function errorText(res: Response): Promise<string> {
  try {
    const d = (await res.json()).detail;
    return typeof d === "string"
      ? d
      : Array.isArray(d)
        ? d.map((e) => e.msg).join("; ")
        : res.statusText;
  } catch {
    return res.statusText;
  }
}

export function viserCard(runId: number): ViserCard {
  const status = h("div", { class: "muted small" });
  const links = h("div");
  const embed = h("div", { class: "viser-embed" });

  const show = (viewers: ViewerInfo[]) =>
    mount(
      links,
      ...viewers.map((v) =>
        h(
          "div",
          { dataset: { viewer: String(v.id) } },
          `${v.mode} viewer `,
          h(
            "a",
            {
              class: "button",
              href: v.url,
              target: "_blank",
              rel: "noopener",
              dataset: { open: "viser" },
            },
            "open",
          ),
          " ",
          h(
            "button",
            {
              type: "button",
              class: "button",
              onclick: () =>
                mount(
                  embed,
                  h("iframe", {
                    src: v.url,
                    title: "viser viewer",
                    style: "width:100%;height:600px;border:0",
                  }),
                ),
            },
            "embed",
          ),
          " ",
          h("button", { type: "button", class: "button", onclick: () => void stop(v.id) }, "stop"),
        ),
      ),
    );

  const refresh = async () => {
    const res = await fetch("/api/viewers");
    if (res.ok)
      show(((await res.json()).data as ViewerInfo[]).filter((v) => v.run_id === runId && v.ready));
  };

  const start = async (mode: "live" | "replay") => {
    status.textContent = `starting the ${mode} viewer…`;
    const res = await fetch("/api/viewers", {
      method: "POST",
      headers: {
        "Content-Type": "application/json",
        Accept: "application/json",
        ...CLIENT_HEADERS,
      },
      body: JSON.stringify({ run_id: runId, mode }),
    });
    status.textContent = res.ok ? "" : `could not start the viewer: ${await errorText(res)}`;
    await refresh();
  };

  const stop = async (id: number) => {
    await fetch(`/api/viewers/${id}`, { method: "DELETE", headers: CLIENT_HEADERS });
    mount(embed);
    await refresh();
  };

  const el = h(
    "section",
    { class: "card viser-card", dataset: { card: "viser" } },
    h("h2", null, "viser viewer"),
    h(
      "p",
      { class: "muted small" },
      "Run the policy live (set its target velocity with a slider) or scrub a recorded rollout.",
    ),
    h(
      "button",
      {
        type: "button",
        class: "button",
        onclick: () => void start("live"),
        dataset: { start: "live" },
      },
      "run live",
    ),
    " ",
    h(
      "button",
      {
        type: "button",
        class: "button",
        onclick: () => void start("replay"),
        dataset: { start: "replay" },
      },
      "replay rollout",
    ),
    status,
    links,
    embed,
  );
  void refresh();
  return { el };
}
