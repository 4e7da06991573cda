"""Sweeps: a base config × a grid (or a named preset of the paper's Tables I–III) as jobs."""

from __future__ import annotations

import contextlib
from collections import Counter
from datetime import UTC, datetime
from typing import Annotated

from fastapi import APIRouter, Query, status

from backend.api.bounds import IdPath, Offset
from backend.api.routes.jobs import JobsDep
from backend.api.schemas.sweeps import PresetPublic, SweepCreate, SweepPublic, SweepsPublic
from backend.jobs.runtime import JobsRuntime
from backend.jobs.sweeps import PRESETS, expand, preset_request
from backend.jobs.validation import stored_config
from storage import Conflict
from storage.entities import Job, Sweep

router = APIRouter(prefix="/sweeps", tags=["sweeps"])


@router.get("/presets")
def list_presets() -> list[PresetPublic]:
    """The named sweeps that reproduce the paper's experiments."""
    return [PresetPublic(name=p.name, description=p.description, base=p.base, grid=p.grid) for p in PRESETS.values()]  # fmt: skip


@router.post("", status_code=status.HTTP_201_CREATED)
def create_sweep(body: SweepCreate, jobs: JobsDep) -> SweepPublic:
    """Expand the grid (inapplicable and repeated combinations dropped) into queued jobs."""
    base, grid = body.base, body.grid
    if body.preset is not None:
        base, grid = preset_request(body.preset, base, grid, body.seeds)
    expansion = expand(base, grid)  # 422 before anything is stored
    label = body.name or body.preset or "sweep"
    # the label is cut so that name + time fits the experiments.name column
    experiment = body.experiment or f"{label[:170]} {datetime.now(UTC):%Y-%m-%d %H:%M:%S}"
    exp = jobs.store.get_or_create_experiment(experiment)
    sweep = jobs.queue.create_sweep(
        name=body.name, experiment_id=exp.id, preset=body.preset, base_config=base, grid=grid,
        dropped=expansion.dropped,
    )  # fmt: skip
    for i, (cfg, values) in enumerate(zip(expansion.configs, expansion.values, strict=True)):
        name = f"{label}-{sweep.id}-{i}: " + ", ".join(f"{k}={v}" for k, v in values.items())
        jobs.submit(
            stored_config(cfg), experiment=exp.id, name=name[:200], priority=body.priority,
            sweep_id=sweep.id, tags=[f"sweep:{sweep.id}"],
        )  # fmt: skip
    jobs.wake()
    return _public(jobs, sweep)


@router.get("")
def list_sweeps(
    jobs: JobsDep, limit: Annotated[int, Query(ge=1, le=1000)] = 50, offset: Offset = 0
) -> SweepsPublic:
    """Sweeps, newest first, each with its jobs' states and progress."""
    sweeps, count = jobs.queue.list_sweeps(limit, offset)
    return SweepsPublic(data=[_public(jobs, s) for s in sweeps], count=count)


@router.get("/{sweep_id}")
def get_sweep(sweep_id: IdPath, jobs: JobsDep) -> SweepPublic:
    """One sweep: how many of its jobs are in each state, overall progress, and every job."""
    return _public(jobs, jobs.queue.get_sweep(sweep_id))


@router.post("/{sweep_id}/cancel")
def cancel_sweep(sweep_id: IdPath, jobs: JobsDep) -> SweepPublic:
    """Cancel every job of the sweep that has not ended."""
    sweep = jobs.queue.get_sweep(sweep_id)
    for job in _jobs_of(jobs, sweep_id):
        if not job.ended:
            with contextlib.suppress(Conflict):  # it ended in the meantime
                jobs.queue.request_cancel(job.id)
    jobs.wake()
    return _public(jobs, sweep)


def _jobs_of(jobs: JobsRuntime, sweep_id: int) -> list[Job]:
    found, _ = jobs.queue.list_jobs(sweep_id=sweep_id, limit=1_000_000)
    return sorted(found, key=lambda j: j.id)


def _public(jobs: JobsRuntime, sweep: Sweep) -> SweepPublic:
    members = jobs.public(_jobs_of(jobs, sweep.id))
    keys = list(sweep.grid)
    done = sum(j["progress"]["steps_done"] for j in members)
    total = sum(j["progress"]["steps_total"] for j in members)
    return SweepPublic(
        **sweep.to_dict(),
        states=dict(Counter(j["state"] for j in members)),
        progress={
            "steps_done": done, "steps_total": total,
            "fraction": min(done / total, 1.0) if total else None,
            "steps_per_s": None, "eta_s": None,
        },
        jobs=[
            {"id": j["id"], "run_id": j["run_id"], "state": j["state"], "progress": j["progress"],
             "values": {k: j["config"].get(k) for k in keys}}
            for j in members
        ],
    )  # fmt: skip
