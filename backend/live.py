"""The live stream's engine: ONE background task polls the store and fans out to SSE subscribers.

Polling `Store.changes_since` (rather than hooking the API's own writes) means points written by
trainers that use the store directly reach the browser too. One poller serves every subscriber,
so a hundred open dashboards cost one query per interval, not a hundred.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import orjson
from starlette.concurrency import run_in_threadpool

from storage import Store

log = logging.getLogger("anycost.live")


@dataclass(frozen=True)
class Message:
    """One SSE message, its JSON encoded once however many subscribers receive it."""

    event: str
    run_id: int
    data: str


@dataclass(eq=False)
class Subscription:
    """A subscriber's queue; `run_id=None` means every run."""

    run_id: int | None
    queue: asyncio.Queue[Message | None] = field(repr=False)
    dropped: bool = False

    def wants(self, run_id: int) -> bool:
        return self.run_id is None or self.run_id == run_id


def _dumps(obj: Any) -> str:
    return orjson.dumps(obj, default=str).decode()


def _payload(event: Any) -> dict[str, Any]:
    return event.to_dict() if hasattr(event, "to_dict") else dict(event)


def messages_from_changes(points_by_run: dict[int, Any], events: Iterable[Any]) -> list[Message]:
    """Turn one `changes_since` result into SSE messages: metrics, status, artifact, event."""
    out = [
        Message("metrics", int(run_id), _dumps({"run_id": int(run_id), "series": series}))
        for run_id, series in points_by_run.items()
        if series
    ]
    for ev in events:
        e = _payload(ev)
        run_id = int(e["run_id"])
        payload = e.get("payload") or {}
        if e["kind"] == "status":
            body = {"run_id": run_id, "status": payload.get("status"), **payload}
            out.append(Message("status", run_id, _dumps(body)))
        elif e["kind"] == "artifact":
            out.append(Message("artifact", run_id, _dumps({"run_id": run_id, "artifact": payload})))
        else:
            out.append(Message("event", run_id, _dumps(e)))
    return out


class LiveHub:
    """Polls the store every `interval` seconds while anyone listens and fans changes out."""

    def __init__(self, store: Store, interval: float = 0.2, queue_size: int = 1000):
        self.store = store
        self.interval = interval
        self.queue_size = queue_size
        self._subs: set[Subscription] = set()
        self._task: asyncio.Task[None] | None = None
        self._cursors: tuple[Any, Any] | None = None
        # Held during a poll: a subscriber joins between polls, never during one, so the cursors a
        # poll advances always covered every run its subscribers watch.
        self._lock = asyncio.Lock()
        self._shutting_down: Callable[[], bool] = lambda: False

    async def start(self) -> None:
        if self._task is None:
            self._task = asyncio.create_task(self._run(), name="anycost-live-poller")

    async def stop(self) -> None:
        """Stop polling and end every open stream."""
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
        self.end_streams()

    def end_streams_when(self, shutting_down: Callable[[], bool]) -> None:
        """Close every stream as soon as `shutting_down()` is true (checked once per poll).

        The server waits for open responses to finish before it runs the app's shutdown, and an
        SSE response never finishes on its own; ending the streams lets the shutdown go ahead.
        """
        self._shutting_down = shutting_down

    def end_streams(self) -> None:
        for sub in list(self._subs):
            self._close(sub)

    async def subscribe(self, run_id: int | None = None) -> Subscription:
        """Register a subscriber; it receives every change stored after this returns."""
        sub = Subscription(run_id, asyncio.Queue(maxsize=self.queue_size))
        async with self._lock:
            if self._cursors is None:
                self._cursors = await run_in_threadpool(self.store.current_cursors)
            self._subs.add(sub)
        return sub

    def unsubscribe(self, sub: Subscription) -> None:
        self._subs.discard(sub)

    def _close(self, sub: Subscription) -> None:
        """Unsubscribe and wake the stream with the end marker (making room for it if full)."""
        self._subs.discard(sub)
        if sub.queue.full():
            sub.queue.get_nowait()
        sub.queue.put_nowait(None)

    def publish(self, messages: Iterable[Message]) -> None:
        for msg in messages:
            for sub in list(self._subs):
                if not sub.wants(msg.run_id):
                    continue
                try:
                    sub.queue.put_nowait(msg)
                except asyncio.QueueFull:
                    # A subscriber that cannot keep up is cut off rather than allowed to stall
                    # everyone; its EventSource reconnects and re-reads history over REST.
                    sub.dropped = True
                    self._close(sub)

    async def _run(self) -> None:
        while True:
            await asyncio.sleep(self.interval)
            if self._shutting_down():
                self.end_streams()
                continue
            try:
                await self.poll_once()
            except asyncio.CancelledError:
                raise
            except Exception:  # noqa: BLE001 - a failed poll must not end the stream for good
                log.exception("live stream poll failed; retrying")

    async def poll_once(self) -> None:
        async with self._lock:
            await self._poll()

    async def _poll(self) -> None:
        if not self._subs:
            # Nobody listens: forget the cursors so the next subscriber starts from "now"
            # instead of receiving everything written while the page was closed.
            self._cursors = None
            return
        # Only fetch the runs someone watches, unless someone watches them all.
        run_ids = None
        if all(s.run_id is not None for s in self._subs):
            run_ids = sorted({s.run_id for s in self._subs if s.run_id is not None})
        points, events, cursors = await run_in_threadpool(
            self.store.changes_since, self._cursors[0], self._cursors[1], run_ids
        )
        self._cursors = tuple(cursors)
        self.publish(messages_from_changes(points, events))
