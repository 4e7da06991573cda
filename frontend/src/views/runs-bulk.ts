/**
 * Actions on the runs selected in the Runs table: add a tag to all of them, or delete them
 * (after one confirmation; runs still queued or training are left alone and said so). Each is
 * one PATCH or DELETE of /api/runs/{id} per run; the table reloads afterwards.
 */

import { api } from "../api/client";
import type { Run } from "../api/types";
import { h, mount } from "../ui/dom";

const ACTIVE = new Set(["queued", "running"]);

export function bulkBar(
  selectedRuns: () => Run[],
  done: (deleted: number[]) => void,
): { el: HTMLElement; update: () => void } {
  const el = h("div", { class: "bulk-bar", hidden: true });
  const note = h("span", { class: "muted small bulk-note" });

  const addTag = async () => {
    const runs = selectedRuns();
    const tag = prompt(`Tag for the ${runs.length} selected runs`)?.trim();
    if (!tag) return;
    await Promise.all(
      runs
        .filter((r) => !r.tags.includes(tag))
        .map((r) => api.updateRun(r.id, { tags: [...r.tags, tag] })),
    );
    note.textContent = `tagged ${runs.length} runs "${tag}"`;
    done([]);
  };

  const remove = async () => {
    const runs = selectedRuns();
    const gone = runs.filter((r) => !ACTIVE.has(r.status));
    const kept = runs.length - gone.length;
    if (!gone.length) {
      note.textContent = "the selected runs are still queued or training: cancel their jobs first";
      return;
    }
    const what =
      `Delete ${gone.length} runs (${gone.map((r) => `#${r.id}`).join(", ")}) with their ` +
      `metrics, params, events and files? This cannot be undone.` +
      (kept ? ` ${kept} still queued or training stay.` : "");
    if (!confirm(what)) return;
    await Promise.all(gone.map((r) => api.deleteRun(r.id)));
    note.textContent =
      `deleted ${gone.length} runs` + (kept ? `; ${kept} still training kept` : "");
    done(gone.map((r) => r.id));
  };

  const update = () => {
    const n = selectedRuns().length;
    el.hidden = n === 0;
    mount(
      el,
      h("span", null, `${n} selected`),
      h(
        "button",
        { type: "button", name: "bulk-tag", class: "button", onclick: () => void addTag() },
        "Add tag…",
      ),
      h(
        "button",
        {
          type: "button",
          name: "bulk-delete",
          class: "button danger",
          onclick: () => void remove(),
        },
        "Delete…",
      ),
      note,
    );
  };
  return { el, update };
}
