"""Request and response models of the HTTP API, one family per resource (Create / Update / Public).

They document the API in /docs (and the dashboard's TypeScript types are generated from that
OpenAPI); the hot metrics path does not go through them point by point (see routes/metrics.py).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from backend.bounds import Config, Int, Json, Tags, Text

RunStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]
# A metric value on the wire: a number, or "nan"/"inf"/"-inf" (JSON has no non-finite numbers).
MetricValue = float | str | None


class Health(BaseModel):
    status: Literal["ok"]
    version: str
    database: str


# -- experiments ------------------------------------------------------------------------------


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


# -- runs -------------------------------------------------------------------------------------


class RunCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    experiment: Text("experiments.name", min_length=1) = "default"
    """experiment name; created when it does not exist"""
    name: Text("runs.name") | None = None
    config: Config = Field(default_factory=dict)
    tags: Tags = Field(default_factory=list)
    notes: Text() | None = None
    seed: Int("runs.seed") | None = None
    task: Text("runs.task") | None = None
    method: Text("runs.method") | None = None
    status: RunStatus = "queued"


class RunUpdate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: Text("runs.name") | None = None
    tags: Tags | None = None
    notes: Text() | None = None
    status: RunStatus | None = None


class MetricSummary(BaseModel):
    latest: MetricValue
    step: int
    wall_time: float | None = None
    min: float | None
    """smallest finite value (null when none was finite)"""
    max: float | None
    count: int


class RunPublic(BaseModel):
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
    created_at: str
    started_at: str | None
    ended_at: str | None
    updated_at: str
    summary: dict[str, MetricSummary] = Field(default_factory=dict)
    """latest / min / max of every metric key"""


class RunDetail(RunPublic):
    params: dict[str, str] = Field(default_factory=dict)
    """the flattened config (and logged params), as stored for filtering"""


class RunsPublic(BaseModel):
    data: list[RunPublic]
    count: int
    """number of runs matching the filters (before limit/offset)"""


class ParamsIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    params: Config
    """nested dicts are flattened with '.'"""


class ParamsPublic(BaseModel):
    params: dict[str, str]


# -- metrics ----------------------------------------------------------------------------------


class MetricsWritten(BaseModel):
    written: int
    """points stored by this request (0 for a repeated Idempotency-Key)"""


class MetricsRewind(BaseModel):
    model_config = ConfigDict(extra="forbid")

    after_step: Int("metrics.step_max", ge=-1)
    """drop the run's points with a step greater than this (-1: all of them)"""


class MetricsRewound(BaseModel):
    discarded: int
    """points that were stored after `after_step` and are gone now"""


class SeriesPublic(BaseModel):
    step: list[int]
    value: list[MetricValue]
    wall_time: list[float]
    count: int
    """points stored for this key (before downsampling)"""
    downsampled: bool


class RunSeriesPublic(BaseModel):
    run_id: int
    series: dict[str, SeriesPublic]


class MultiRunSeriesPublic(BaseModel):
    runs: dict[str, dict[str, SeriesPublic]]


class MetricKeysPublic(BaseModel):
    data: list[str]


# -- events and artifacts ---------------------------------------------------------------------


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


class ArtifactPublic(BaseModel):
    id: int
    run_id: int
    kind: str
    path: str
    """relative to the run's directory"""
    step: int | None
    metadata: dict[str, Any]
    size: int
    created_at: str


class ArtifactsPublic(BaseModel):
    data: list[ArtifactPublic]
