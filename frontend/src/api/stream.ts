/**
 * Live updates over the backend's Server-Sent Events (/api/stream, /api/runs/{id}/stream).
 * EventSource reconnects by itself; after a reconnect, or a `resync` event (the server dropped
 * the backlog of a client that fell behind, or a resumed run dropped points), the view is told
 * so it can re-read its state over REST. The header's live dot shows whether every open stream is connected.
 */

import type { StreamArtifact, StreamMetrics, StreamResync, StreamStatus } from "./types";

export interface StreamHandlers {
  metrics?: (m: StreamMetrics) => void;
  status?: (s: StreamStatus) => void;
  artifact?: (a: StreamArtifact) => void;
  event?: (e: Record<string, unknown>) => void;
  /** the stream is connected for the first time: state read over REST from now on misses nothing */
  opened?: () => void;
  /** the stream came back after a drop: refetch state */
  reconnected?: () => void;
  /** the server says what this view holds may be stale (see StreamResync): refetch it.
   * Without this handler, `reconnected` is called. */
  resync?: (r: StreamResync) => void;
}

const open = new Map<EventSource, boolean>();
const listeners = new Set<(state: "live" | "connecting" | "off") => void>();

function notify(): void {
  const states = [...open.values()];
  const state = !states.length ? "off" : states.every(Boolean) ? "live" : "connecting";
  for (const l of listeners) l(state);
}

/** Follow the overall stream state (for the header's indicator). */
export function onStreamState(fn: (state: "live" | "connecting" | "off") => void): void {
  listeners.add(fn);
  notify();
}

/** Subscribe to an SSE endpoint; returns the function that closes it. */
export function subscribe(url: string, h: StreamHandlers): () => void {
  const es = new EventSource(url);
  let wasOpen = false;
  open.set(es, false);
  notify();
  const parse =
    <T>(fn: ((v: T) => void) | undefined) =>
    (ev: MessageEvent) => {
      if (!fn) return;
      try {
        fn(JSON.parse(ev.data) as T);
      } catch (e) {
        console.warn("bad stream message", e);
      }
    };
  es.addEventListener("metrics", parse(h.metrics));
  es.addEventListener("status", parse(h.status));
  es.addEventListener("artifact", parse(h.artifact));
  es.addEventListener("event", parse(h.event));
  es.addEventListener(
    "resync",
    parse<StreamResync>((r) => (h.resync ? h.resync(r) : h.reconnected?.())),
  );
  // `ready` comes once the server has registered the subscription (onopen fires when headers
  // arrive, which can be a moment earlier): history read over REST after it misses no point.
  es.addEventListener("ready", () => {
    open.set(es, true);
    notify();
    if (wasOpen) h.reconnected?.();
    else h.opened?.();
    wasOpen = true;
  });
  es.onerror = () => {
    if (!open.has(es)) return;
    open.set(es, false);
    notify();
  };
  return () => {
    es.close();
    open.delete(es);
    notify();
  };
}
