"""Metrics: batch writes, rewinds and columnar series (the hot write path does not go through
these models point by point, see routes/metrics.py)."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict

from backend.api.bounds import int_bounds

# A metric value on the wire: a number, or "nan"/"inf"/"-inf" (JSON has no non-finite numbers).
MetricValue = float | str | None


class MetricSummary(BaseModel):
    latest: MetricValue
    step: int
    wall_time: float | None = None
    min: float | None
    """smallest finite value (null when none was finite)"""
    max: float | None
    count: int


class MetricsWritten(BaseModel):
    written: int
    """points stored by this request (0 for a repeated Idempotency-Key)"""


class MetricsRewind(BaseModel):
    model_config = ConfigDict(extra="forbid")

    after_step: Annotated[int, int_bounds("metrics.step_max", ge=-1)]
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
