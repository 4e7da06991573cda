"""Artifacts: files in a run's directory (uploads are multipart forms, see routes/artifacts.py)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel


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
