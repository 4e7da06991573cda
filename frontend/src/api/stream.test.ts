import { afterEach, describe, expect, it, vi } from "vitest";
import { subscribe } from "./stream";

/** Just enough of EventSource to dispatch named events by hand. */
class FakeEventSource {
  static last: FakeEventSource;
  listeners = new Map<string, ((ev: MessageEvent) => void)[]>();
  onerror: (() => void) | null = null;
  constructor(public url: string) {
    FakeEventSource.last = this;
  }
  addEventListener(kind: string, fn: (ev: MessageEvent) => void): void {
    this.listeners.set(kind, [...(this.listeners.get(kind) ?? []), fn]);
  }
  emit(kind: string, data: unknown): void {
    for (const fn of this.listeners.get(kind) ?? [])
      fn({ data: JSON.stringify(data) } as MessageEvent);
  }
  close(): void {}
}

describe("subscribe", () => {
  afterEach(() => vi.unstubAllGlobals());

  it("hands a resync to its handler, or to reconnected when a view has none", () => {
    vi.stubGlobal("EventSource", FakeEventSource);
    const resync = vi.fn();
    const close = subscribe("/api/runs/3/stream", { resync });
    FakeEventSource.last.emit("resync", {
      run_id: 3,
      reason: "rewind",
      after_step: 150,
      discarded: 12,
    });
    expect(resync).toHaveBeenCalledWith({
      run_id: 3,
      reason: "rewind",
      after_step: 150,
      discarded: 12,
    });
    close();

    const reconnected = vi.fn();
    const closeAll = subscribe("/api/stream", { reconnected });
    FakeEventSource.last.emit("resync", { run_id: null, reason: "behind" });
    expect(reconnected).toHaveBeenCalledTimes(1);
    closeAll();
  });
});
