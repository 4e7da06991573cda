/**
 * Actions on the runs selected in the Runs table: add a tag to all of them, archive or restore
 * them (archived runs leave the table unless it shows archived ones), or delete them (after one
 * confirmation; runs still queued or training are left alone and said so). Each is
 * one PATCH or DELETE of /api/runs/{id} per run; the table reloads afterwards.
 */

import { api } from "../api/client";
import type { Run } from "../api/types";
import { count } from "../lib/format";
import { isTraining } from "../lib/runs";
import { h, mount } from "../ui/dom";

export function bulkBar(
  selectedRuns: () => Run[],
  done: (deleted: number[], archived?: number[]) => void,
): { el: HTMLElement; update: () => void } {
  const el = h("div", { class: "bulk-bar", hidden: true });
  const note = h("span", { class: "muted small bulk-note" });

  const addTag = async () => {
    const runs = selectedRuns();
    const tag = prompt(`Tag for the ${count(runs.length, "selected run")}`)?.trim();
    if (!tag) return;
    // each run's tags as the server has them now, not as the table last showed them
    const results = await Promise.allSettled(
      runs.map(async (r) => {
        const now = await api.getRun(r.id);
        if (!now.tags.includes(tag)) await api.updateRun(r.id, { tags: [...now.tags, tag] });
      }),
    );
    const failed = results.filter((x) => x.status === "rejected").length;
    note.textContent =
      `tagged ${count(runs.length - failed, "run")} "${tag}"` +
      (failed ? `; ${failed} failed` : "");
    done([]);
  };

  const archive = async (archived: boolean) => {
    const runs = selectedRuns();
    const results = await Promise.allSettled(runs.map((r) => api.updateRun(r.id, { archived })));
    const changed = runs.filter((_, i) => results[i].status === "fulfilled").map((r) => r.id);
    const failed = results.length - changed.length;
    note.textContent =
      `${archived ? "archived" : "restored"} ${count(changed.length, "run")}` +
      (failed ? `; ${failed} failed` : "");
    done([], archived ? changed : []);
  };

  const remove = async () => {
    const runs = selectedRuns();
    const gone = runs.filter((r) => !isTraining(r));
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
    const results = await Promise.allSettled(gone.map((r) => api.deleteRun(r.id)));
    const deleted = gone.filter((_, i) => results[i].status === "fulfilled").map((r) => r.id);
    const failed = results.length - deleted.length; // e.g. 409: a job started meanwhile
    note.textContent =
      `deleted ${count(deleted.length, "run")}` +
      (kept ? `; ${kept} still training kept` : "") +
      (failed ? `; ${failed} refused by the server (still training?)` : "");
    done(deleted);
  };

  const update = () => {
    const n = selectedRuns().length;
    // What the last action did stays in view after it emptied the selection (archiving the
    // only selected run takes its row, and so the selection, away).
    el.hidden = n === 0 && !note.textContent;
    if (n === 0) {
      mount(el, note);
      return;
    }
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
          name: "bulk-archive",
          class: "button",
          title: "hide from the Runs table, Compare and Tables (restore any time)",
          onclick: () => void archive(true),
        },
        "Archive",
      ),
      selectedRuns().some((r) => r.archived_at)
        ? h(
            "button",
            {
              type: "button",
              name: "bulk-restore",
              class: "button",
              onclick: () => void archive(false),
            },
            "Restore",
          )
        : null,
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
