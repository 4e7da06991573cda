"""The persistent job queue: the `jobs` (and `sweeps`) rows, and every state change made to them.

Each change is one short transaction with a condition on the current state (`UPDATE … WHERE
state = 'queued'`), so two schedulers — two backends on one PostgreSQL, or a backend and an
`anycost worker` — never both take a job, and an API request (cancel, retry) never overwrites a
change a scheduler made a moment earlier. Claiming also locks the rows it reads with
`FOR UPDATE SKIP LOCKED` on PostgreSQL; on SQLite the store's write transactions begin with
BEGIN IMMEDIATE, which serialises claimers on the database's write lock.

States: queued → running → succeeded | failed | cancelled; `cancelling` is the short-lived state
between a cancel request and the process ending (the scheduler that owns the job sees it and
signals the process).
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping, Sequence
from typing import Any

from sqlalchemy import func, select, update

from storage import models
from storage.db import make_sessionmaker
from storage.entities import ENDED_STATES, JOB_STATES, Job, Sweep
from storage.errors import Conflict, NotFound
from storage.models import utcnow
from storage.store import Store

__all__ = ["ACTIVE", "ENDED_STATES", "JOB_STATES", "RETRYABLE", "JobQueue"]

ACTIVE = ("running", "cancelling")
RETRYABLE = ("failed", "cancelled")


class JobQueue:
    """Job and sweep rows in `store`'s database."""

    def __init__(self, store: Store):
        self.store = store
        self._read = make_sessionmaker(store.engine)
        self._write = make_sessionmaker(store.write_engine)

    # ---- submitting --------------------------------------------------------------------------
    def submit(
        self,
        config: Mapping[str, Any],
        *,
        experiment: str | int = "default",
        name: str | None = None,
        tags: Sequence[str] = (),
        priority: int = 0,
        sweep_id: int | None = None,
    ) -> Job:
        """Create the job's run (status queued, named `name` or run-<id>) and the queued job.

        The run exists from the start so that the dashboard lists it and so that every later
        attempt (retry, recovery) attaches to this one run instead of creating another.
        """
        config = dict(config)
        run = self.store.create_run(
            experiment=experiment, name=name, config=config,
            tags=list(tags),
            seed=config.get("seed"), task=config.get("task"), method=config.get("method"),
            status="queued",
        )  # fmt: skip
        try:
            with self._write.begin() as s:
                row = models.Job(
                    run_id=run.id, experiment_id=run.experiment_id, sweep_id=sweep_id,
                    config=config, priority=priority, state="queued", attempts=0,
                )  # fmt: skip
                s.add(row)
                s.flush()
                return Job.of(row)
        except Exception:
            self.store.delete_run(run.id)  # no run without its job
            raise

    # ---- reading -----------------------------------------------------------------------------
    def get(self, job_id: int) -> Job:
        with self._read() as s:
            row = s.get(models.Job, job_id)
            if row is None:
                raise NotFound(f"job {job_id} not found")
            return Job.of(row)

    def list_jobs(
        self,
        state: str | Sequence[str] | None = None,
        experiment_id: int | None = None,
        sweep_id: int | None = None,
        run_id: int | None = None,
        limit: int = 100,
        offset: int = 0,
        run_ids: Sequence[int] | None = None,
    ) -> tuple[list[Job], int]:
        """Newest first, with the total count of matching jobs (``run_ids``: only the jobs of
        these runs, e.g. a page of the runs table)."""
        J = models.Job
        q = select(J)
        if state:
            q = q.where(J.state.in_([state] if isinstance(state, str) else list(state)))
        if experiment_id is not None:
            q = q.where(J.experiment_id == experiment_id)
        if sweep_id is not None:
            q = q.where(J.sweep_id == sweep_id)
        if run_id is not None:
            q = q.where(J.run_id == run_id)
        if run_ids is not None:
            q = q.where(J.run_id.in_(list(run_ids)))
        with self._read() as s:
            total = s.scalar(select(func.count()).select_from(q.subquery()))
            rows = s.scalars(q.order_by(J.id.desc()).limit(limit).offset(offset))
            return [Job.of(r) for r in rows], int(total or 0)

    def active(self) -> list[Job]:
        """Jobs some scheduler holds (running or being cancelled)."""
        jobs, _ = self.list_jobs(state=ACTIVE, limit=1_000_000)
        return jobs

    def owners(self, job_ids: Sequence[int]) -> dict[int, tuple[str, str | None]]:
        """{job id: (state, worker)} for the given jobs."""
        if not job_ids:
            return {}
        J = models.Job
        with self._read() as s:
            rows = s.execute(select(J.id, J.state, J.worker).where(J.id.in_(list(job_ids))))
            return {i: (state, worker) for i, state, worker in rows}

    # ---- the scheduler's side ----------------------------------------------------------------
    def claim(self, worker: str, executor: str, limit: int) -> list[Job]:
        """Atomically move up to `limit` queued jobs (highest priority, then oldest) to running."""
        if limit <= 0:
            return []
        J = models.Job
        now = utcnow()
        claimed: list[int] = []
        with self._write.begin() as s:
            q = select(J.id).where(J.state == "queued").order_by(J.priority.desc(), J.id)
            q = q.limit(limit)
            if s.get_bind().dialect.name == "postgresql":
                q = q.with_for_update(skip_locked=True)
            for job_id in s.scalars(q).all():
                # The row check: whatever the database's locking, only one claimer sees the
                # UPDATE match, because the first one changed the state it matches on.
                res = s.execute(
                    update(J)
                    .where(J.id == job_id, J.state == "queued")
                    .values(
                        state="running", worker=worker, executor=executor,
                        attempts=J.attempts + 1, started_at=now, heartbeat_at=now,
                        ended_at=None, exit_code=None, error=None, pid=None, external_id=None,
                    )
                    .execution_options(synchronize_session=False)
                )  # fmt: skip
                if res.rowcount == 1:
                    claimed.append(job_id)
        return [self.get(i) for i in claimed]

    def _set(self, job_id: int, where: Mapping[str, Any], **values: Any) -> bool:
        """UPDATE the job WHERE each given column has the given value (a tuple: one of)."""
        J = models.Job
        cond = [J.id == job_id]
        for col, val in where.items():
            c = getattr(J, col)
            cond.append(c.in_(val) if isinstance(val, tuple) else c == val)
        with self._write.begin() as s:
            res = s.execute(
                update(J).where(*cond).values(**values).execution_options(synchronize_session=False)
            )
            return res.rowcount == 1

    def mark_launched(
        self,
        job_id: int,
        worker: str,
        *,
        pid: int | None,
        external_id: str | None,
        log_path: str | None,
    ) -> bool:
        return self._set(
            job_id, {"worker": worker}, pid=pid, external_id=external_id, log_path=log_path
        )

    def heartbeat(self, worker: str, job_ids: Sequence[int]) -> None:
        if not job_ids:
            return
        J = models.Job
        with self._write.begin() as s:
            s.execute(
                update(J)
                .where(J.id.in_(list(job_ids)), J.worker == worker, J.state.in_(ACTIVE))
                .values(heartbeat_at=utcnow())
                .execution_options(synchronize_session=False)
            )

    def finish(
        self, job_id: int, worker: str, state: str, exit_code: int | None, error: str | None
    ) -> bool:
        """Record the end of an attempt; False if the job is no longer this worker's."""
        assert state in ENDED_STATES
        return self._set(
            job_id, {"worker": worker, "state": ACTIVE},
            state=state, exit_code=exit_code, error=error, ended_at=utcnow(),
        )  # fmt: skip

    def requeue(self, job_id: int, expect_worker: str | None, reason: str) -> bool:
        """Put an active job back in the queue (it resumes from its last checkpoint)."""
        return self._set(
            job_id, {"worker": expect_worker, "state": ACTIVE},
            state="queued", worker=None, pid=None, heartbeat_at=None, external_id=None,
            error=reason,
        )  # fmt: skip

    def adopt(self, job_id: int, old_worker: str | None, worker: str) -> bool:
        """Take over an active job whose owner died while its process lives on (Ray)."""
        return self._set(
            job_id, {"worker": old_worker, "state": ACTIVE}, worker=worker, heartbeat_at=utcnow()
        )

    def run_status(self, run_id: int | None) -> str | None:
        """The status of a job's run (None when it has none or it was deleted)."""
        if run_id is None:
            return None
        try:
            return self.store.get_run(run_id).status
        except NotFound:
            return None

    def set_run_status(self, run_id: int | None, status: str) -> None:
        """Mirror a job's state in its run (a deleted run is no error)."""
        if run_id is not None:
            with contextlib.suppress(NotFound):
                self.store.set_status(run_id, status)

    # ---- the API's side ----------------------------------------------------------------------
    def request_cancel(self, job_id: int) -> Job:
        """A queued job ends at once; a running one is signalled by its scheduler. 409 if ended."""
        if self._set(job_id, {"state": "queued"}, state="cancelled", ended_at=utcnow()):
            job = self.get(job_id)
            self.set_run_status(job.run_id, "cancelled")
            return job
        self._set(job_id, {"state": "running"}, state="cancelling")
        job = self.get(job_id)
        if job.ended:
            raise Conflict(f"job {job_id} has already ended ({job.state}); nothing to cancel")
        return job

    def retry(self, job_id: int) -> Job:
        """Queue a failed or cancelled job again; its run resumes from the last checkpoint."""
        if not self._set(
            job_id, {"state": RETRYABLE},
            state="queued", worker=None, pid=None, heartbeat_at=None, external_id=None,
            exit_code=None, error=None, ended_at=None,
        ):  # fmt: skip
            job = self.get(job_id)
            raise Conflict(
                f"job {job_id} is {job.state}; only {' or '.join(RETRYABLE)} jobs can be retried"
            )
        job = self.get(job_id)
        self.set_run_status(job.run_id, "queued")
        return job

    # ---- sweeps ------------------------------------------------------------------------------
    def create_sweep(
        self,
        *,
        name: str | None,
        experiment_id: int,
        preset: str | None,
        base_config: Mapping[str, Any],
        grid: Mapping[str, Any],
        dropped: int,
    ) -> Sweep:
        with self._write.begin() as s:
            row = models.Sweep(
                name=name, experiment_id=experiment_id, preset=preset,
                base_config=dict(base_config), grid=dict(grid), dropped=dropped,
            )  # fmt: skip
            s.add(row)
            s.flush()
            return Sweep.of(row)

    def get_sweep(self, sweep_id: int) -> Sweep:
        with self._read() as s:
            row = s.get(models.Sweep, sweep_id)
            if row is None:
                raise NotFound(f"sweep {sweep_id} not found")
            return Sweep.of(row)

    def list_sweeps(self, limit: int = 100, offset: int = 0) -> tuple[list[Sweep], int]:
        with self._read() as s:
            total = s.scalar(select(func.count()).select_from(models.Sweep))
            q = select(models.Sweep).order_by(models.Sweep.id.desc()).limit(limit).offset(offset)
            rows = s.scalars(q)
            return [Sweep.of(r) for r in rows], int(total or 0)
