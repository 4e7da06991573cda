"""Experiments: a named group of runs (Create / Public)."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict

from backend.api.bounds import text_bounds


class ExperimentCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: Annotated[str, text_bounds("experiments.name", min_length=1)]
    description: Annotated[str, text_bounds()] | None = None


class ExperimentPublic(BaseModel):
    id: int
    name: str
    description: str | None
    created_at: str


class ExperimentsPublic(BaseModel):
    data: list[ExperimentPublic]
    count: int
