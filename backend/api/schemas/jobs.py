"""Jobs: a typed training config queued to run (Create / Public), with progress and logs."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from backend.api.bounds import Tags, int_bounds, json_bounds, text_bounds

JobState = Literal["queued", "running", "cancelling", "succeeded", "failed", "cancelled"]


class JobCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    config: Annotated[dict[str, Any], json_bounds()] = Field(default_factory=dict)
    """a TrainConfig (GET /api/jobs/schema); omitted fields take the task preset's values"""
    experiment: Annotated[str, text_bounds("experiments.name", min_length=1)] = "default"
    name: Annotated[str, text_bounds("runs.name")] | None = None
    tags: Tags = Field(default_factory=list)
    priority: Annotated[int, int_bounds("jobs.priority")] = 0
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
