"""GET /api/tasks: the trainer's task registry (units, reward ranges, velocity or not) for the UI.

Read from trainer.task_specs, which is torch- and dm_control-free, so the backend stays light.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from fastapi import APIRouter

from trainer.task_specs import TASK_SPECS

router = APIRouter(tags=["tasks"])


@router.get("/tasks")
def list_tasks() -> dict[str, Any]:
    """Every task the trainer knows, keyed by name."""
    return {"data": [asdict(spec) for spec in TASK_SPECS.values()], "count": len(TASK_SPECS)}
