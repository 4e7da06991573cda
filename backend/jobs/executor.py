"""The executor interface the scheduler drives: start an attempt, poll it, cancel or kill it.

An executor knows nothing about the queue; the scheduler owns all state changes. Two exist:
`local` (subprocesses on this machine, backend/jobs/local.py) and `ray` (Ray's job submission
API, backend/jobs/ray.py).
"""

from __future__ import annotations

import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from storage.entities import Job


@dataclass
class Handle:
    """One running attempt of a job, as the scheduler tracks it."""

    job_id: int
    run_id: int
    attempt: int
    log_file: Path
    pid: int | None = None
    external_id: str | None = None
    process: subprocess.Popen | None = field(default=None, repr=False)
    cancel_sent: float | None = None
    """monotonic time the graceful stop was sent (SIGTERM / Ray stop_job)"""
    killed: bool = False
    """True once the forced stop was sent after the grace period"""
    abandoned: bool = False
    """Ray: the attempt never left PENDING, so the forced stop gave up waiting for it"""


@dataclass(frozen=True)
class Outcome:
    """How an attempt ended."""

    exit_code: int | None
    status: str | None = None
    """the executor's own verdict when it has one (Ray: succeeded / failed / cancelled)"""
    message: str | None = None
    """the executor's explanation of a failure, if any"""


class Executor(Protocol):
    name: str
    keeps_running: bool
    """True when attempts outlive the scheduler (Ray): on restart they are re-attached, and a
    scheduler that stops leaves them running instead of stopping them."""

    def start(self, job: Job, log_file: Path, resume: bool) -> Handle: ...

    def poll(self, handle: Handle) -> Outcome | None:
        """None while the attempt runs."""
        ...

    def cancel(self, handle: Handle) -> None:
        """Ask the attempt to stop (the trainer checkpoints and exits)."""
        ...

    def kill(self, handle: Handle) -> None:
        """Stop it now (after the grace period)."""
        ...

    def attach(self, job: Job, log_file: Path) -> Handle | None:
        """A handle on an attempt started by a scheduler that is gone, if it still runs."""
        ...
