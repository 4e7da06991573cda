"""What the app holds for jobs: the queue, the scheduler (unless the executor is off), and the
submit and read helpers the job and sweep routes share."""

from __future__ import annotations

import asyncio
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from backend.jobs.progress import progress
from backend.jobs.scheduler import Scheduler, build_scheduler
from storage import Store
from storage.entities import Job
from storage.jobs import JobQueue

if TYPE_CHECKING:
    from backend.settings import Settings


class JobsRuntime:
    def __init__(self, settings: Settings, store: Store):
        self.store = store
        self.queue = JobQueue(store)
        self.scheduler: Scheduler | None = build_scheduler(settings, store)

    def start(self) -> None:
        if self.scheduler is not None:
            self.scheduler.start()

    async def stop(self) -> None:
        if self.scheduler is not None:
            await asyncio.to_thread(self.scheduler.stop)

    def wake(self) -> None:
        """Let the scheduler act on a new job or a cancel now rather than at its next tick."""
        if self.scheduler is not None:
            self.scheduler.wake()

    def submit(self, config: Mapping[str, Any], *, name: str | None = None, **kw: Any) -> Job:
        """Queue a job (JobQueue.submit) whose run is named after its config unless `name`."""
        return self.queue.submit(config, name=name or default_run_name(config), **kw)

    def public(self, jobs: Sequence[Job]) -> list[dict[str, Any]]:
        """Jobs as the API shows them, each with its progress (one metrics query for all)."""
        run_ids = [j.run_id for j in jobs if j.run_id is not None]
        summaries = self.store.metric_summary(run_ids) if run_ids else {}
        return [
            {**j.to_dict(), "progress": progress(j.config, j.state, summaries.get(j.run_id, {}))}
            for j in jobs
        ]


def default_run_name(config: Mapping[str, Any]) -> str:
    """A name a user can read in the runs table: task, method, what sets it apart, seed."""
    parts = [str(config.get("task", "run")), str(config.get("method", ""))]
    if config.get("target_range"):
        lo, hi = config["target_range"]
        parts.append(f"z∈[{lo:g},{hi:g}]")
    elif config.get("target") is not None:
        parts.append(f"v={config['target']:g}")
    elif config.get("bound") is not None:
        parts.append(f"r̄={config['bound']:g}")
    if config.get("alpha") is not None:
        parts.append(f"α={config['alpha']:g}")
    parts.append(f"seed {config.get('seed', 0)}")
    return " ".join(p for p in parts if p)
