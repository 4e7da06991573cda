"""Run events (Create / Public)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from backend.api.bounds import Int, Json, Text


class EventCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    kind: Text("events.kind", min_length=1)
    step: Int("events.step", ge=0) | None = None
    payload: Json() = Field(default_factory=dict)


class EventPublic(BaseModel):
    id: int
    run_id: int
    step: int | None
    kind: str
    payload: dict[str, Any]
    created_at: str | None


class EventsPublic(BaseModel):
    data: list[EventPublic]
