"""The live stream's engine: ONE background task polls the store and fans out to SSE subscribers.

Polling `Store.changes_since` (rather than hooking the API's own writes) means points written by
trainers that use the store directly reach the browser too. One poller serves every subscriber,
so a hundred open dashboards cost one query per interval, not a hundred.

Each subscriber's backlog is bounded in bytes (and messages): a client that reads slower than
the store is written to cannot grow the server's memory (it leaves at most the bound unread, or
one poll's messages when those alone are larger; each message is split to at most a quarter of
the bound). When a poll's messages would cross the bound while earlier ones are still unread,
the backlog is replaced by one `resync` message and the stream goes on; the client refetches
over REST, which covers everything dropped (later messages repeat some of it; clients replace a
repeated step). A `rewind` event (a resumed trainer dropped its run's points after a step) is
sent as a `resync` for that run too, since points the client holds are gone from the store.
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


# Bytes a queued message costs besides its JSON text (the objects around it), so that a flood of
# tiny messages is bounded too.
MESSAGE_OVERHEAD = 200


@dataclass(frozen=True)
class Message:
    """One SSE message, its JSON encoded once however many subscribers receive it."""

    event: str
    run_id: int | None
    data: str

    @property
    def size(self) -> int:
        return len(self.data) + MESSAGE_OVERHEAD


def resync_message(run_id: int | None, reason: str, **detail: Any) -> Message:
    """Tells a client to refetch (one run's state, or everything when `run_id` is None)."""
    return Message("resync", run_id, _dumps({"run_id": run_id, "reason": reason, **detail}))


@dataclass(eq=False)
class Subscription:
    """A subscriber's queue, bounded by `max_bytes` and `max_messages`; `run_id=None` means
    every run."""

    run_id: int | None
    max_bytes: int = 2 << 20
    max_messages: int = 1000
    queue: asyncio.Queue[Message | None] = field(default_factory=asyncio.Queue, repr=False)
    queued_bytes: int = 0
    resyncs: int = 0  # how often its backlog was replaced by a resync

    def wants(self, run_id: int | None) -> bool:
        return self.run_id is None or self.run_id == run_id

    def offer(self, msgs: list[Message]) -> None:
        """Queue one poll's messages; if messages of earlier polls are still unread and the
        total crosses a bound, the backlog and these messages make way for one resync.

        A client that reads each poll's messages before the next never gets a resync, however
        large one poll's output is; one that stops reading holds at most the bounds (or a single
        poll's output, when that alone is larger).
        """
        unread = self.queue.qsize()
        size = sum(m.size for m in msgs)
        if unread and (
            self.queued_bytes + size > self.max_bytes or unread + len(msgs) > self.max_messages
        ):
            while not self.queue.empty():
                self.queue.get_nowait()
            self.queued_bytes = 0
            self.resyncs += 1
            self._put(resync_message(self.run_id, "behind"))
            return  # the refetch the resync asks for covers them
        for m in msgs:
            self._put(m)

    def _put(self, msg: Message) -> None:
        self.queue.put_nowait(msg)
        self.queued_bytes += msg.size

    def end(self) -> None:
        """Wake the stream with the end marker (it closes; the browser reconnects)."""
        self.queue.put_nowait(None)

    async def next(self) -> Message | None:
        """The next message, or None at the end of the stream."""
        msg = await self.queue.get()
        if msg is not None:
            self.queued_bytes -= msg.size
        return msg


def _dumps(obj: Any) -> str:
    return orjson.dumps(obj, default=str).decode()


def _payload(event: Any) -> dict[str, Any]:
    return event.to_dict() if hasattr(event, "to_dict") else dict(event)


# The most one point takes in a metrics message's JSON: step, value and wall time with commas.
POINT_JSON_BYTES = 80


def metrics_messages(run_id: int, series: dict[str, Any], max_bytes: int) -> list[Message]:
    """One run's new points as `metrics` messages of about `max_bytes` at most each.

    The SSE layer holds a few encoded messages per client on top of its queue (FastAPI's producer
    and keep-alive streams, the one being sent), so the size of one message bounds that too.
    """
    per = max(1, max_bytes // POINT_JSON_BYTES)  # points per message
    if sum(len(cols["step"]) for cols in series.values()) <= per:
        return [Message("metrics", run_id, _dumps({"run_id": run_id, "series": series}))]
    pieces: list[dict[str, Any]] = []
    piece: dict[str, Any] = {}
    count = 0
    for key, cols in series.items():
        i, n = 0, len(cols["step"])
        while i < n:
            take = min(per - count, n - i)
            piece[key] = {c: v[i : i + take] for c, v in cols.items()}
            i, count = i + take, count + take
            if count == per:
                pieces.append(piece)
                piece, count = {}, 0
    if piece:
        pieces.append(piece)
    return [Message("metrics", run_id, _dumps({"run_id": run_id, "series": p})) for p in pieces]


def messages_from_changes(
    points_by_run: dict[int, Any], events: Iterable[Any], max_message_bytes: int = 256 << 10
) -> list[Message]:
    """Turn one `changes_since` result into SSE messages: metrics, status, artifact, event."""
    out = [
        msg
        for run_id, series in points_by_run.items()
        if series
        for msg in metrics_messages(int(run_id), series, max_message_bytes)
    ]
    for ev in events:
        e = _payload(ev)
        run_id = int(e["run_id"])
        payload = e.get("payload") or {}
        if e["kind"] == "rewind":
            detail = {k: payload.get(k) for k in ("after_step", "discarded")}
            out.append(resync_message(run_id, "rewind", **detail))
        elif e["kind"] == "status":
            body = {"run_id": run_id, "status": payload.get("status"), **payload}
            out.append(Message("status", run_id, _dumps(body)))
        elif e["kind"] == "artifact":
            out.append(Message("artifact", run_id, _dumps({"run_id": run_id, "artifact": payload})))
        else:
            out.append(Message("event", run_id, _dumps(e)))
    return out


class LiveHub:
    """Polls the store every `interval` seconds while anyone listens and fans changes out."""

    def __init__(
        self,
        store: Store,
        interval: float = 0.2,
        queue_size: int = 1000,
        queue_bytes: int = 2 << 20,
    ):
        self.store = store
        self.interval = interval
        self.queue_size = queue_size
        self.queue_bytes = queue_bytes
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
        sub = Subscription(run_id, self.queue_bytes, self.queue_size)
        async with self._lock:
            if self._cursors is None:
                self._cursors = await run_in_threadpool(self.store.current_cursors)
            self._subs.add(sub)
        return sub

    def unsubscribe(self, sub: Subscription) -> None:
        self._subs.discard(sub)

    def _close(self, sub: Subscription) -> None:
        self._subs.discard(sub)
        sub.end()

    def publish(self, messages: Iterable[Message]) -> None:
        """Fan one poll's messages out (each subscriber gets its runs' share at once)."""
        messages = list(messages)
        for sub in list(self._subs):
            mine = [m for m in messages if sub.wants(m.run_id)]
            if mine:
                sub.offer(mine)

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
            except Exception:  # a failed poll must not end the stream for good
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
        assert self._cursors is not None  # subscribe() sets them before it adds a subscriber
        points, events, cursors = await run_in_threadpool(
            self.store.changes_since, self._cursors[0], self._cursors[1], run_ids
        )
        self._cursors = tuple(cursors)
        # a message is at most a quarter of a subscriber's byte bound (256 KiB by default)
        size = max(16 << 10, min(256 << 10, self.queue_bytes // 4))
        self.publish(messages_from_changes(points, events, size))
