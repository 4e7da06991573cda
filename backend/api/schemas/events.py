"""Run events (Create / Public)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from backend.api.bounds import int_bounds, json_bounds, text_bounds


class EventCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    kind: Annotated[str, text_bounds("events.kind", min_length=1)]
    step: Annotated[int, int_bounds("events.step", ge=0)] | None = None
    payload: Annotated[dict[str, Any], json_bounds()] = Field(default_factory=dict)


class EventPublic(BaseModel):
    id: int
    run_id: int
    step: int | None
    kind: str
    payload: dict[str, Any]
    created_at: str | None


class EventsPublic(BaseModel):
    data: list[EventPublic]
