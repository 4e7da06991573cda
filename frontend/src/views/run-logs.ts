/**
 * The run view's live log tail: the newest job of the run (GET /api/jobs?run_id=), its last 200
 * lines (GET /api/jobs/{id}/logs?tail=200), then new lines as they are written
 * (/api/jobs/{id}/logs/stream, SSE). Runs logged from outside the jobs API have no job and no
 * card. Kept out of run.ts so that view only mounts it.
 */

import { api } from "../api/client";
import type { Job } from "../api/types";
import { isActive } from "../lib/jobs";
import { h, mount } from "../ui/dom";

const TAIL = 200;
/** lines kept on the page: a long run's log grows without end */
const KEEP = 2000;
const RECHECK_MS = 5000;

/** Add the log card to the run view in `root`; returns the function that stops following. */
export function mountLogTail(root: HTMLElement, runId: number): () => void {
  const info = h("span", { class: "muted small" });
  const pre = h("pre", { class: "log-tail", dataset: { lines: "0" } });
  const card = h(
    "section",
    { class: "card log-card", hidden: true },
    h("div", { class: "card-head" }, h("h2", null, "Log"), info),
    pre,
  );
  // Right under the run's cards (config, latest evaluation, artifacts), above the charts.
  const cards = root.querySelector(":scope > .cards");
  if (cards) cards.after(card);
  else root.append(card);

  let job: Job | undefined;
  let es: EventSource | undefined;
  let attempt = 0;
  let stopped = false;
  let recheck: ReturnType<typeof setInterval> | undefined;

  const atBottom = () => pre.scrollHeight - pre.scrollTop - pre.clientHeight < 24;
  const setLines = (lines: readonly string[], replace: boolean) => {
    const follow = atBottom();
    if (replace) pre.replaceChildren();
    for (const line of lines) pre.append(`${line}\n`);
    while (pre.childNodes.length > KEEP) pre.firstChild?.remove();
    pre.dataset.lines = String(pre.childNodes.length);
    if (follow || replace) pre.scrollTop = pre.scrollHeight;
  };
  const separator = (n: number) => {
    pre.append(h("span", { class: "log-sep" }, `── attempt ${n} ──\n`));
  };
  const describe = (state: string) => {
    if (!job) return;
    info.textContent = `job #${job.id} · attempt ${attempt || job.attempts} · ${state}`;
    info.dataset.state = state;
  };

  const follow = (j: Job) => {
    es?.close();
    // Each (re)connection starts with the log's tail as it is then: it replaces what is shown,
    // so nothing written between the REST read and the stream is missed or shown twice.
    let snapshot = true;
    es = new EventSource(api.jobLogStreamUrl(j.id, TAIL));
    es.onopen = () => {
      snapshot = true;
    };
    es.addEventListener("log", (ev) => {
      const msg = JSON.parse((ev as MessageEvent).data) as { attempt: number; lines: string[] };
      if (!snapshot && msg.attempt !== attempt) separator(msg.attempt);
      attempt = msg.attempt;
      setLines(msg.lines, snapshot);
      snapshot = false;
      describe(job?.state === "queued" ? "running" : (job?.state ?? "running"));
    });
    es.addEventListener("end", (ev) => {
      const msg = JSON.parse((ev as MessageEvent).data) as { state: string; error: string | null };
      es?.close();
      es = undefined;
      if (job) job = { ...job, state: msg.state as Job["state"] };
      describe(msg.error ? `${msg.state}: ${msg.error}` : msg.state);
    });
  };

  const start = async () => {
    const found = (await api.listJobs({ run_id: runId, limit: 1 })).data[0];
    if (!found || stopped) return;
    const retried = job !== undefined && found.attempts !== job.attempts;
    job = found;
    card.hidden = false;
    if (!retried) {
      const logs = await api.jobLogs(found.id, TAIL);
      if (stopped) return;
      attempt = logs.attempt;
      setLines(logs.lines, true);
      if (!logs.lines.length)
        mount(
          pre,
          h(
            "span",
            { class: "muted" },
            found.state === "queued" ? "queued: no output yet" : "no output",
          ),
        );
    }
    describe(found.state);
    if (isActive(found.state) && !es) follow(found);
  };

  // A retried or resumed job writes a new attempt's log after the stream ended: look again now
  // and then while the page is open (the stream itself follows attempts while it is open).
  const check = () => {
    if (stopped || es) return;
    void start().catch(() => undefined);
  };
  start()
    .catch((e: Error) => {
      card.hidden = false;
      info.textContent = `could not read the log: ${e.message}`;
    })
    .finally(() => {
      if (!stopped) recheck = setInterval(check, RECHECK_MS);
    });

  return () => {
    stopped = true;
    es?.close();
    clearInterval(recheck);
  };
}
