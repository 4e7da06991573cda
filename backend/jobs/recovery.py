"""Reconciling jobs whose scheduler is gone: on start, and periodically for other machines.

A job is *active* (running or cancelling) while some scheduler owns it; `jobs.worker` names that
scheduler as `host:pid:token`. Its owner counts as gone when
  - it ran on this host and its pid is dead (or is our own pid with another token: a container
    restarted with the same pid 1), or
  - its heartbeat is older than `lost_after` seconds (any host; the only signal across machines).
Such a job is lost. A Ray attempt lives on the cluster, so a Ray scheduler re-attaches to it
instead. A local attempt whose trainer somehow survived its owner is stopped first (SIGTERM: it
checkpoints), so that two trainers never write one run. A job whose run already says
"succeeded" (the trainer finished; its server died before it saw the exit) ends succeeded; any
other is, per ANYCOST_ON_LOST, requeued — the next attempt attaches to the same run with
`--resume`, continuing from its last checkpoint (points logged after it are dropped, since it
logs those steps again) — or failed.
"""

from __future__ import annotations

import logging
import os
import socket
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

from backend.jobs.executor import Executor, Handle
from backend.jobs.local import is_trainer_of, pid_alive, stop_orphan
from storage.entities import Job
from storage.jobs import JobQueue

log = logging.getLogger("anycost.jobs")

ON_LOST = ("requeue", "fail")


@dataclass(frozen=True)
class WorkerId:
    host: str
    pid: int
    token: str

    @classmethod
    def new(cls) -> WorkerId:
        return cls(socket.gethostname(), os.getpid(), os.urandom(3).hex())

    @classmethod
    def parse(cls, text: str | None) -> WorkerId | None:
        try:
            host, pid, token = (text or "").rsplit(":", 2)
            return cls(host, int(pid), token)
        except ValueError:
            return None

    def __str__(self) -> str:
        return f"{self.host}:{self.pid}:{self.token}"


def owner_gone(job: Job, me: WorkerId, lost_after_s: float, now: datetime) -> str | None:
    """Why `job`'s owner counts as gone, or None while it may still be running it."""
    owner = WorkerId.parse(job.worker)
    if owner == me:
        return None
    if owner is not None and owner.host == me.host:
        if owner.pid == me.pid:
            return f"its scheduler {owner} was restarted"
        if not pid_alive(owner.pid):
            return f"its scheduler {owner} is no longer running"
    beat = job.heartbeat_at or job.started_at
    if beat is None or now - beat > timedelta(seconds=lost_after_s):
        return f"no heartbeat from {job.worker} for over {lost_after_s:g} s"
    return None


class Recovery:
    """Finds lost jobs and requeues, fails or (Ray) re-attaches them."""

    def __init__(
        self,
        queue: JobQueue,
        executor: Executor,
        me: WorkerId,
        *,
        on_lost: str,
        lost_after_s: float,
        grace_s: float,
        log_file: Callable[[Job], Path],
    ):
        if on_lost not in ON_LOST:
            raise ValueError(f"on_lost must be one of {', '.join(ON_LOST)}")
        self.queue, self.executor, self.me = queue, executor, me
        self.on_lost, self.lost_after_s, self.grace_s = on_lost, lost_after_s, grace_s
        self.log_file = log_file

    def sweep(self) -> list[Handle]:
        """Handle every lost job once; returns handles of re-attached (Ray) attempts."""
        adopted: list[Handle] = []
        now = datetime.now(UTC)
        for job in self.queue.active():
            if job.executor == "ray" and self.executor.name != "ray":
                continue  # only a Ray scheduler can tell whether a Ray attempt still runs
            reason = owner_gone(job, self.me, self.lost_after_s, now)
            if reason is None:
                continue
            handle = self._reattach(job)
            if handle is not None:
                adopted.append(handle)
                continue
            self._stop_survivor(job)
            self.lose(job, reason)
        return adopted

    def _reattach(self, job: Job) -> Handle | None:
        if not self.executor.keeps_running or job.executor != self.executor.name:
            return None
        handle = self.executor.attach(job, self.log_file(job))
        if handle is not None and self.queue.adopt(job.id, job.worker, str(self.me)):
            log.info("job %s: re-attached to %s", job.id, handle.external_id)
            return handle
        return None

    def _stop_survivor(self, job: Job) -> None:
        owner = WorkerId.parse(job.worker)
        if job.pid is None or owner is None or owner.host != self.me.host:
            return
        if is_trainer_of(job.pid, job.run_id):
            log.warning("job %s: stopping trainer pid %s left by %s", job.id, job.pid, owner)
            stop_orphan(job.pid, self.grace_s)

    def lose(self, job: Job, reason: str) -> None:
        """Requeue (or fail) one lost job; a job being cancelled simply ends cancelled."""
        if job.state == "cancelling":
            self._end(job, "cancelled", f"lost while cancelling: {reason}")
        elif self.queue.run_status(job.run_id) == "succeeded":
            # The trainer finished and said so in its run; only its exit went unseen (the server
            # died first). Running it again would evaluate and log its last step a second time.
            if self.queue.finish(job.id, job.worker or "", "succeeded", None, None):
                log.warning("job %s had succeeded while %s; marked succeeded", job.id, reason)
        elif self.on_lost == "requeue":
            if self.queue.requeue(job.id, job.worker, f"requeued: {reason}"):
                log.warning("job %s lost (%s); requeued to resume", job.id, reason)
                self.queue.set_run_status(job.run_id, "queued")
        else:
            self._end(job, "failed", f"lost: {reason}")

    def _end(self, job: Job, state: str, error: str) -> None:
        if self.queue.finish(job.id, job.worker or "", state, None, error):
            log.warning("job %s: %s", job.id, error)
            self.queue.set_run_status(job.run_id, state)
