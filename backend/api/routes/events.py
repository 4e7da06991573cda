"""Run events: evaluations, errors, notes and the store's own status/artifact records."""

from __future__ import annotations

from fastapi import APIRouter, status

from backend.api.bounds import IdPath, IdQuery
from backend.api.deps import StoreDep
from backend.api.schemas.events import EventCreate, EventPublic, EventsPublic
from storage.protocol import RUN_EVENTS

router = APIRouter(tags=["events"])


@router.post(RUN_EVENTS, status_code=status.HTTP_201_CREATED)
def log_event(run_id: IdPath, body: EventCreate, store: StoreDep) -> EventPublic:
    """Record a structured event."""
    event = store.log_event(run_id, body.kind, body.payload, body.step)
    return EventPublic(**event.to_dict())


@router.get(RUN_EVENTS)
def list_events(
    run_id: IdPath,
    store: StoreDep,
    kind: str | None = None,
    after_id: IdQuery = None,
) -> EventsPublic:
    """A run's events in order, optionally of one kind or after an event id."""
    events = store.list_events(run_id, kind=kind, after_id=after_id)
    return EventsPublic(data=[EventPublic(**e.to_dict()) for e in events])
