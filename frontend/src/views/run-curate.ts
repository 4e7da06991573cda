/**
 * Curating a run from its page: add and remove tags, write notes, archive or restore it (an
 * archived run leaves the lists but keeps everything), delete the run (after a
 * confirmation naming what goes with it). Each change is a PATCH or DELETE of /api/runs/{id};
 * `changed` receives the run as the server stored it, so the page shows what is saved.
 */

import { ApiError, api } from "../api/client";
import type { RunDetail } from "../api/types";
import { navigate } from "../router";
import { isTraining } from "../lib/runs";
import { h } from "../ui/dom";

export function curateControls(
  run: RunDetail,
  changed: (run: RunDetail) => void,
  draftNotes?: string,
): HTMLElement {
  const message = h("p", { class: "error curate-error", role: "alert" });
  const save = async (body: { tags?: string[]; notes?: string; archived?: boolean }) => {
    message.textContent = "";
    try {
      changed(await api.updateRun(run.id, body));
    } catch (e) {
      message.textContent = `Not saved: ${e instanceof ApiError ? JSON.stringify(e.detail) : e}`;
    }
  };

  const addTag = h("input", {
    type: "text",
    name: "add-tag",
    placeholder: "add a tag ⏎",
    onkeydown: (ev: KeyboardEvent) => {
      const input = ev.target as HTMLInputElement;
      const tag = input.value.trim();
      if (ev.key !== "Enter" || !tag) return;
      if (!run.tags.includes(tag)) void save({ tags: [...run.tags, tag] });
      input.value = "";
    },
  });
  const tags = h(
    "div",
    { class: "tags" },
    run.tags.map((t) =>
      h(
        "span",
        { class: "tag", "data-tag": t },
        t,
        h(
          "button",
          {
            type: "button",
            class: "chip-x",
            title: `remove the tag ${t}`,
            onclick: () => void save({ tags: run.tags.filter((x) => x !== t) }),
          },
          "×",
        ),
      ),
    ),
    addTag,
  );

  const notes = h("textarea", { name: "notes", rows: 2, placeholder: "notes…" });
  notes.value = draftNotes ?? run.notes ?? ""; // unsaved text survives a re-render
  notes.dataset.saved = run.notes ?? "";
  const saveNotes = h(
    "button",
    {
      type: "button",
      name: "save-notes",
      class: "button",
      onclick: () => void save({ notes: notes.value }),
    },
    "Save notes",
  );

  const active = isTraining(run);
  const del = h(
    "button",
    {
      type: "button",
      name: "delete-run",
      class: "button danger",
      disabled: active,
      title: active ? "cancel its job first: a running trainer still writes to it" : "",
      onclick: async () => {
        const what = `Delete run #${run.id}${run.name ? ` (${run.name})` : ""} with its metrics, params, events and files? This cannot be undone.`;
        if (!confirm(what)) return;
        try {
          await api.deleteRun(run.id);
          navigate("/runs");
        } catch (e) {
          message.textContent = `Not deleted: ${e instanceof ApiError ? JSON.stringify(e.detail) : e}`;
        }
      },
    },
    "Delete run",
  );

  const archived = Boolean(run.archived_at);
  const archive = h(
    "button",
    {
      type: "button",
      name: archived ? "restore-run" : "archive-run",
      class: "button",
      title: archived
        ? `archived ${run.archived_at}: bring it back into the lists`
        : "hide it from the Runs table, Compare and Tables; nothing is deleted",
      onclick: () => void save({ archived: !archived }),
    },
    archived ? "Restore" : "Archive",
  );

  return h(
    "div",
    { class: "curate" },
    tags,
    h("div", { class: "curate-notes" }, notes, saveNotes),
    h(
      "div",
      { class: "curate-actions" },
      archived ? h("span", { class: "badge archived" }, "archived") : null,
      archive,
      del,
    ),
    message,
  );
}
