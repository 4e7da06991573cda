"""Experiments: a named group of runs (Create / Public)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

from backend.api.bounds import Text


class ExperimentCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: Text("experiments.name", min_length=1)
    description: Text() | None = None


class ExperimentPublic(BaseModel):
    id: int
    name: str
    description: str | None
    created_at: str


class ExperimentsPublic(BaseModel):
    data: list[ExperimentPublic]
    count: int
