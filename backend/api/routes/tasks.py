"""GET /api/tasks: the trainer's task registry (units, reward ranges, velocity or not) for the UI.

Read from trainer.task_specs, which is torch- and dm_control-free, so the backend stays light.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from fastapi import APIRouter

from trainer.config import PRESETS
from trainer.task_specs import TASK_SPECS

router = APIRouter(tags=["tasks"])


@router.get("/tasks")
def list_tasks() -> dict[str, Any]:
    """Every task the trainer knows, with the hyperparameters its preset sets (what an empty
    field of the launch form trains with)."""
    data = [{**asdict(spec), "preset": PRESETS.get(name, {})} for name, spec in TASK_SPECS.items()]
    return {"data": data, "count": len(TASK_SPECS)}
