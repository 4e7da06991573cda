"""Runs and their params (Create / Update / Public / Detail)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import AwareDatetime, BaseModel, BeforeValidator, ConfigDict, Field, StrictBool

from backend.api.bounds import Config, Tags, int_bounds, text_bounds
from backend.api.schemas.metrics import MetricSummary


def _iso_text(value: Any) -> Any:
    # pydantic also takes a number as Unix seconds; the schema says ISO 8601 text (the fuzzer
    # sent 0 and it was accepted)
    if not isinstance(value, str):
        raise ValueError("an ISO 8601 date-time with its zone, e.g. 2023-11-14T22:13:20Z")
    return value


IsoTime = Annotated[AwareDatetime, BeforeValidator(_iso_text)]
"""an ISO 8601 date-time with its zone"""

RunStatus = Literal["queued", "running", "succeeded", "failed", "cancelled", "killed"]


class RunCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    experiment: Annotated[str, text_bounds("experiments.name", min_length=1)] = "default"
    """experiment name; created when it does not exist"""
    name: Annotated[str, text_bounds("runs.name")] | None = None
    config: Config = Field(default_factory=dict)
    tags: Tags = Field(default_factory=list)
    notes: Annotated[str, text_bounds()] | None = None
    seed: Annotated[int, int_bounds("runs.seed")] | None = None
    task: Annotated[str, text_bounds("runs.task")] | None = None
    method: Annotated[str, text_bounds("runs.method")] | None = None
    status: RunStatus = "queued"
    started_at: IsoTime | None = None
    """when the run started, with its zone (an imported run's original start); default: now,
    for a run created running"""


class RunUpdate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: Annotated[str, text_bounds("runs.name")] | None = None
    tags: Tags | None = None
    notes: Annotated[str, text_bounds()] | None = None
    status: RunStatus | None = None
    ended_at: IsoTime | None = None
    """with an ended status: when the run ended, with its zone (an import's original end);
    default: now"""
    archived: StrictBool | None = None
    """true hides the run from lists (GET /api/runs?archived=include shows it); false restores"""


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
    archived_at: str | None = None
    """when the run was archived (hidden from lists by default), else null"""
    summary: dict[str, MetricSummary] = Field(default_factory=dict)
    """latest / min / max of every metric key (in a list: of the keys it asked for)"""
    last_step: int | None = None
    """the highest step of any of the run's metrics (its progress where it has no job), set
    where the summary may hold only some keys"""


class RunDetail(RunPublic):
    params: dict[str, str] = Field(default_factory=dict)
    """the flattened config (and logged params), as stored for filtering"""
    experiment: str | None = None
    """the name of the run's experiment"""


class RunFacetsPublic(BaseModel):
    task: list[str]
    method: list[str]


class RunsPublic(BaseModel):
    data: list[RunPublic]
    count: int
    """number of runs matching the filters (before limit/offset)"""
    metric_keys: list[str] = []
    """every metric key the runs of this page have, whatever `summary_keys` kept in their
    summaries (the Runs page's column choices)"""


class ParamsIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    params: Config
    """nested dicts are flattened with '.'"""


class ParamsPublic(BaseModel):
    params: dict[str, str]
