"""Request and response models of /api/jobs and /api/sweeps (Create / Public families)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from backend.bounds import Int, Json, Tags, Text

JobState = Literal["queued", "running", "cancelling", "succeeded", "failed", "cancelled"]


class JobCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    config: Json() = Field(default_factory=dict)
    """a TrainConfig (GET /api/jobs/schema); omitted fields take the task preset's values"""
    experiment: Text("experiments.name", min_length=1) = "default"
    name: Text("runs.name") | None = None
    tags: Tags = Field(default_factory=list)
    priority: Int("jobs.priority") = 0
    """higher runs first; equal priorities run in submission order"""


class Progress(BaseModel):
    steps_done: int
    steps_total: int
    fraction: float | None
    steps_per_s: float | None
    eta_s: float | None
    """seconds left at the current rate (running jobs only)"""


class JobPublic(BaseModel):
    id: int
    run_id: int | None
    experiment_id: int | None
    sweep_id: int | None
    config: dict[str, Any]
    state: JobState
    priority: int
    attempts: int
    executor: str | None
    external_id: str | None
    worker: str | None
    pid: int | None
    heartbeat_at: str | None
    exit_code: int | None
    error: str | None
    """the last error line of the log, or why the job was requeued or failed"""
    log_path: str | None
    created_at: str
    started_at: str | None
    ended_at: str | None
    progress: Progress


class JobsPublic(BaseModel):
    data: list[JobPublic]
    count: int


class LogsPublic(BaseModel):
    job_id: int
    attempt: int
    path: str | None
    """the log's path in the run's artifact directory"""
    lines: list[str]


class SweepCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    preset: Text("sweeps.preset") | None = None
    """a named preset (GET /api/sweeps/presets): table-1, table-2 or table-3"""
    base: Json() = Field(default_factory=dict)
    """config values shared by every job (laid over the preset's)"""
    grid: Json(dict[str, list[Any]]) = Field(default_factory=dict)
    """field → values; the sweep is every combination that applies"""
    seeds: int = Field(4, ge=1, le=100)
    """with a preset: seeds 0 … seeds−1 (the paper averages over 4)"""
    name: Text("sweeps.name") | None = None
    experiment: Text("experiments.name", min_length=1) | None = None
    """experiment of the sweep's runs (default: the sweep's name or preset, made unique)"""
    priority: Int("jobs.priority") = 0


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
