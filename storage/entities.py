"""Plain, immutable views of stored rows: what the store hands out (ORM rows stay inside).

Every entity is built the same way, by `Entity.of(row)`: each field is read from the row's
attribute of the same name (or the one `_columns` names), and JSON columns are copied, so an
entity never shares a mutable dict or list with a session. Adding a column to an entity is one
line, its field.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass, field, fields
from datetime import datetime
from functools import cache
from typing import Any, ClassVar, Self

JOB_STATES = ("queued", "running", "cancelling", "succeeded", "failed", "cancelled")
"""a job's `state`: queued → running → succeeded | failed | cancelled (storage/jobs.py)"""
ENDED_STATES = ("succeeded", "failed", "cancelled")


def _iso(t: datetime | None) -> str | None:
    return t.isoformat() if t else None  # aware: models.UTCDateTime tags SQLite's values as UTC


@cache
def _containers(cls: type) -> dict[str, type]:
    """field name → dict or list, for the fields that hold a JSON object or array."""
    hints = typing.get_type_hints(cls)
    out = {}
    for f in fields(cls):
        origin = typing.get_origin(hints[f.name]) or hints[f.name]
        if origin in (dict, list):
            out[f.name] = origin
    return out


@dataclass(frozen=True)
class Entity:
    _columns: ClassVar[dict[str, str]] = {}
    """entity field → ORM attribute, where the two names differ"""

    @classmethod
    def of(cls, row: Any) -> Self:
        """The entity of an ORM row (a NULL JSON column reads as an empty dict or list)."""
        # mypy checks a class against Hashable with the instance's __hash__; a class is hashable
        containers = _containers(cls)  # type: ignore[arg-type]
        values = {}
        for f in fields(cls):
            v = getattr(row, cls._columns.get(f.name, f.name))
            if f.name in containers:
                v = containers[f.name](v or ())
            values[f.name] = v
        return cls(**values)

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
    archived_at: datetime | None


@dataclass(frozen=True)
class Artifact(Entity):
    _columns: ClassVar[dict[str, str]] = {"metadata": "meta"}  # `metadata` is taken in SQLAlchemy

    id: int
    run_id: int
    kind: str
    path: str
    step: int | None
    metadata: dict[str, Any]
    size: int
    created_at: datetime


@dataclass(frozen=True)
class Event(Entity):
    id: int
    run_id: int
    step: int | None
    kind: str
    payload: dict[str, Any] = field(default_factory=dict)
    created_at: datetime | None = None


@dataclass(frozen=True)
class Job(Entity):
    """One training job of the queue (storage/jobs.py) and its current attempt."""

    id: int
    run_id: int | None
    experiment_id: int | None
    sweep_id: int | None
    config: dict[str, Any]
    state: str
    priority: int
    attempts: int
    executor: str | None
    external_id: str | None
    worker: str | None
    pid: int | None
    heartbeat_at: datetime | None
    exit_code: int | None
    error: str | None
    log_path: str | None
    created_at: datetime
    started_at: datetime | None
    ended_at: datetime | None

    @property
    def ended(self) -> bool:
        return self.state in ENDED_STATES


@dataclass(frozen=True)
class Sweep(Entity):
    id: int
    name: str | None
    experiment_id: int | None
    preset: str | None
    base_config: dict[str, Any]
    grid: dict[str, Any]
    dropped: int
    created_at: datetime
