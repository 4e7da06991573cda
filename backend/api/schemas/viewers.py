"""Viewers: viser viewers started for a run (Create / Public)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from storage.limits import MAX_ID


class ViewerCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    run_id: int = Field(ge=1, le=MAX_ID)
    mode: Literal["replay", "live"] = "live"
    """replay: scrub a recorded rollout; live: run the policy with a target slider"""
    rollout: str | None = Field(None, min_length=1, max_length=500)
    """replay: path or id of one of the run's `rollout-states` artifacts (default: its latest)"""


class ViewerPublic(BaseModel):
    id: int
    run_id: int
    mode: str
    rollout: str | None
    url: str
    """the viser page (open it, or embed it in an iframe)"""
    state_url: str
    """the viewer's state as JSON"""
    pid: int
    started_at: str
    ready: bool


class ViewersPublic(BaseModel):
    data: list[ViewerPublic]
    count: int
