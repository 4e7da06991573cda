"""Sweeps: a base config × a grid (or a preset of the paper's tables) as jobs (Create / Public)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from backend.api.bounds import int_bounds, json_bounds, text_bounds
from backend.api.schemas.jobs import JobState, Progress


class SweepCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    preset: Annotated[str, text_bounds("sweeps.preset")] | None = None
    """a named preset (GET /api/sweeps/presets): table-1, table-2 or table-3"""
    base: Annotated[dict[str, Any], json_bounds()] = Field(default_factory=dict)
    """config values shared by every job (laid over the preset's)"""
    grid: Annotated[dict[str, list[Any]], json_bounds()] = Field(default_factory=dict)
    """field → values; the sweep is every combination that applies"""
    seeds: int = Field(4, ge=1, le=100)
    """with a preset: seeds 0 … seeds−1 (the paper averages over 4)"""
    name: Annotated[str, text_bounds("sweeps.name")] | None = None
    experiment: Annotated[str, text_bounds("experiments.name", min_length=1)] | None = None
    """experiment of the sweep's runs (default: the sweep's name or preset, made unique)"""
    priority: Annotated[int, int_bounds("jobs.priority")] = 0


class SweepJob(BaseModel):
    id: int
    run_id: int | None
    state: JobState
    values: dict[str, Any]
    """the grid values this job was made from"""
    progress: Progress


class SweepPublic(BaseModel):
    id: int
    name: str | None
    experiment_id: int | None
    preset: str | None
    base_config: dict[str, Any]
    grid: dict[str, Any]
    dropped: int
    """combinations not run because they did not apply or repeated another"""
    created_at: str
    states: dict[str, int]
    """number of jobs in each state"""
    progress: Progress
    """steps over all jobs"""
    jobs: list[SweepJob]


class SweepsPublic(BaseModel):
    data: list[SweepPublic]
    count: int


class PresetPublic(BaseModel):
    name: str
    description: str
    base: dict[str, Any]
    grid: dict[str, list[Any]]
