"""Plain, immutable views of stored rows: what the store hands out (ORM rows stay inside)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from datetime import datetime
from typing import Any

from storage import models


def _iso(t: datetime | None) -> str | None:
    return t.isoformat() if t else None  # aware: models.UTCDateTime tags SQLite's values as UTC


@dataclass(frozen=True)
class Entity:
    def to_dict(self) -> dict[str, Any]:
        # Shallow, not dataclasses.asdict: asdict deep-copies every nested config and payload
        # recursively (a deeply nested one raised RecursionError for every reader of the list).
        return {
            f.name: _iso(v) if isinstance(v := getattr(self, f.name), datetime) else v
            for f in fields(self)
        }


@dataclass(frozen=True)
class Experiment(Entity):
    id: int
    name: str
    description: str | None
    created_at: datetime

    @classmethod
    def of(cls, row: models.Experiment) -> Experiment:
        return cls(row.id, row.name, row.description, row.created_at)


@dataclass(frozen=True)
class Run(Entity):
    id: int
    experiment_id: int
    name: str | None
    status: str
    config: dict[str, Any]
    tags: list[str]
    notes: str | None
    seed: int | None
    task: str | None
    method: str | None
    created_at: datetime
    started_at: datetime | None
    ended_at: datetime | None
    updated_at: datetime

    @classmethod
    def of(cls, row: models.Run) -> Run:
        return cls(
            row.id,
            row.experiment_id,
            row.name,
            row.status,
            dict(row.config or {}),
            list(row.tags or []),
            row.notes,
            row.seed,
            row.task,
            row.method,
            row.created_at,
            row.started_at,
            row.ended_at,
            row.updated_at,
        )


@dataclass(frozen=True)
class Artifact(Entity):
    id: int
    run_id: int
    kind: str
    path: str
    step: int | None
    metadata: dict[str, Any]
    size: int
    created_at: datetime

    @classmethod
    def of(cls, row: models.Artifact) -> Artifact:
        return cls(
            row.id,
            row.run_id,
            row.kind,
            row.path,
            row.step,
            dict(row.meta or {}),
            row.size,
            row.created_at,
        )


@dataclass(frozen=True)
class Event(Entity):
    id: int
    run_id: int
    step: int | None
    kind: str
    payload: dict[str, Any] = field(default_factory=dict)
    created_at: datetime | None = None

    @classmethod
    def of(cls, row: models.Event) -> Event:
        return cls(row.id, row.run_id, row.step, row.kind, dict(row.payload or {}), row.created_at)
