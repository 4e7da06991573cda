"""What the app holds for jobs: the queue, the scheduler (unless the executor is off), and the
read helpers the job and sweep routes share."""

from __future__ import annotations

import asyncio
from collections.abc import Sequence
from typing import Any

from backend.jobs.progress import progress
from backend.jobs.queue import JobQueue, JobView
from backend.jobs.scheduler import Scheduler, build_scheduler
from storage import Store


class JobsRuntime:
    def __init__(self, settings, store: Store):  # noqa: ANN001 - backend.settings.Settings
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

    def public(self, jobs: Sequence[JobView]) -> list[dict[str, Any]]:
        """Jobs as the API shows them, each with its progress (one metrics query for all)."""
        run_ids = [j.run_id for j in jobs if j.run_id is not None]
        summaries = self.store.metric_summary(run_ids) if run_ids else {}
        return [
            {**j.to_dict(), "progress": progress(j.config, j.state, summaries.get(j.run_id, {}))}
            for j in jobs
        ]
