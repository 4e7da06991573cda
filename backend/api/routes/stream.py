"""Live streams (Server-Sent Events): new points, status changes, artifacts and events as stored.

Events: `metrics` {"run_id", "series": {key: {step, value, wall_time}}}, `status` {"run_id",
"status"}, `artifact` {"run_id", "artifact"}, `event` (any other run event), and `resync`
{"run_id" (null: every run), "reason"}: refetch that state over REST, because the client fell
so far behind that its backlog (ANYCOST_STREAM_QUEUE_BYTES) was dropped (reason "behind"), or a
resumed trainer dropped the run's points after "after_step" (reason "rewind"). A first `ready`
event says the subscription is live (a client that loads history on `ready` misses no point);
a `: ping` comment follows every 15 s of silence.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, Depends
from fastapi.sse import EventSourceResponse, ServerSentEvent

from backend.api.bounds import IdPath
from backend.api.deps import HubDep, StoreDep
from backend.services.live import LiveHub

router = APIRouter(tags=["stream"])

# Browsers' EventSource reconnects after this many ms when a stream ends (e.g. a slow reader
# that was cut off, or a server restart).
RETRY_MS = 2000


def existing_run(run_id: IdPath, store: StoreDep) -> int:
    """404 before the stream starts, not an error in the middle of it."""
    return store.get_run(run_id).id


async def _messages(hub: LiveHub, run_id: int | None) -> AsyncIterator[ServerSentEvent]:
    sub = await hub.subscribe(run_id)
    try:
        yield ServerSentEvent(event="ready", raw_data="{}", retry=RETRY_MS)
        while (msg := await sub.next()) is not None:
            yield ServerSentEvent(raw_data=msg.data, event=msg.event)
    finally:
        hub.unsubscribe(sub)


@router.get("/stream", response_class=EventSourceResponse)
async def stream_all(hub: HubDep) -> AsyncIterator[ServerSentEvent]:
    """Changes of every run."""
    async for event in _messages(hub, None):
        yield event


@router.get("/runs/{run_id}/stream", response_class=EventSourceResponse)
async def stream_run(
    run_id: Annotated[int, Depends(existing_run)], hub: HubDep
) -> AsyncIterator[ServerSentEvent]:
    """Changes of one run."""
    async for event in _messages(hub, run_id):
        yield event
