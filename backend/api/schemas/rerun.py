"""Rerun: a run's recordings, heatmaps and the URLs that open them in the bundled viewer."""

from __future__ import annotations

from pydantic import BaseModel


class RecordingPublic(BaseModel):
    path: str
    kind: str
    """rerun-rollout | rerun-training"""
    step: int | None
    url: str
    """the .rrd itself"""
    viewer_url: str
    """the bundled viewer opened on it"""
    metadata: dict


class HeatmapPublic(BaseModel):
    path: str
    step: int | None
    url: str
    metadata: dict
    """axes (x, y: name, low, high, points) and the colour scale's value_range"""


class RunRecordings(BaseModel):
    run_id: int
    viewer: str
    """the bundled viewer's page"""
    recordings: list[RecordingPublic]
    heatmaps: list[HeatmapPublic]
    live_url: str | None
    """gRPC proxy of a running job's live stream (opt-in), else null"""
    live_viewer_url: str | None
    pareto_viewer_url: str
    """the viewer on the Pareto recording of the run's experiment"""
