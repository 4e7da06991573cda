"""The scheduler: one thread that claims queued jobs and runs them through an executor.

Every `poll_interval` it (1) reaps attempts that ended and records their outcome, (2) signals
attempts whose job was asked to cancel (SIGTERM / Ray stop; the forced stop after the grace
period), (3) writes heartbeats, (4) now and then looks for jobs lost by other schedulers, and
(5) claims queued jobs up to `max_jobs` at once (FIFO within priority; storage/jobs.py
makes the claim atomic across processes and machines). The API calls `wake()` after a submit or
cancel so that nothing waits for the next tick.

Local trainers are started from this thread and nowhere else: their parent-death signal is tied
to the thread that forked them (backend/jobs/local.py).
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

from backend.jobs.command import TrainerTarget, describe_exit, last_error_line, log_relpath
from backend.jobs.executor import Executor, Handle, Outcome
from backend.jobs.recovery import Recovery, WorkerId
from storage import NotFound, Store
from storage.entities import Job
from storage.jobs import ACTIVE, ENDED_STATES, JobQueue

if TYPE_CHECKING:
    from backend.settings import Settings

log = logging.getLogger("anycost.jobs")


class Scheduler:
    def __init__(
        self,
        store: Store,
        executor: Executor,
        *,
        max_jobs: int,
        poll_interval: float = 1.0,
        heartbeat_interval: float = 5.0,
        lost_after: float = 60.0,
        cancel_grace: float = 30.0,
        on_lost: str = "requeue",
    ):
        self.store = store
        self.queue = JobQueue(store)
        self.executor = executor
        self.max_jobs = max_jobs
        self.poll_interval = poll_interval
        self.heartbeat_interval = heartbeat_interval
        self.cancel_grace = cancel_grace
        self.me = WorkerId.new()
        self.recovery = Recovery(
            self.queue, executor, self.me, on_lost=on_lost, lost_after_s=lost_after,
            grace_s=cancel_grace, log_file=self.log_file,
        )  # fmt: skip
        self.recover_every = max(lost_after / 2, poll_interval)
        self._handles: dict[int, Handle] = {}
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_beat = self._last_recover = 0.0

    @property
    def worker_id(self) -> str:
        return str(self.me)

    def running(self) -> list[int]:
        """Ids of the jobs this scheduler is running now."""
        return sorted(self._handles)

    def log_file(self, job: Job) -> Path:
        assert job.run_id is not None
        return self.store.run_dir(job.run_id) / log_relpath(job.id, job.attempts)

    # ---- lifecycle ---------------------------------------------------------------------------
    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="anycost-scheduler", daemon=True)
            self._thread.start()

    def wake(self) -> None:
        self._wake.set()

    def stop(self, timeout: float | None = None) -> None:
        """Stop claiming; local attempts get SIGTERM, checkpoint and are requeued to resume."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout if timeout is not None else self.cancel_grace + 15)
            self._thread = None

    def _run(self) -> None:
        log.info(
            "scheduler %s: %s executor, up to %d jobs", self.me, self.executor.name, self.max_jobs
        )
        self._recover()  # before claiming anything: lost jobs go back to the queue first
        while not self._stop.is_set():
            try:
                self.tick()
            except Exception:  # one bad tick (database busy…) must not stop jobs
                log.exception("scheduler tick failed; retrying")
            self._wake.wait(self.poll_interval)
            self._wake.clear()
        self._shutdown()

    def tick(self) -> None:
        self._reap()
        self._follow_requests()
        now = time.monotonic()
        if now - self._last_beat >= self.heartbeat_interval:
            self.queue.heartbeat(self.worker_id, list(self._handles))
            self._last_beat = now
        if now - self._last_recover >= self.recover_every:
            self._recover()
        if not self._stop.is_set():
            self._claim()

    # ---- steps -------------------------------------------------------------------------------
    def _recover(self) -> None:
        self._last_recover = time.monotonic()
        for handle in self.recovery.sweep():
            self._handles[handle.job_id] = handle

    def _claim(self) -> None:
        free = self.max_jobs - len(self._handles)
        for job in self.queue.claim(self.worker_id, self.executor.name, free):
            self._launch(job)

    def _launch(self, job: Job) -> None:
        if job.run_id is None:
            self.queue.finish(job.id, self.worker_id, "failed", None, "the job's run was deleted")
            return
        log_file = self.log_file(job)
        rel = log_relpath(job.id, job.attempts)
        try:
            handle = self.executor.start(job, log_file, resume=job.attempts > 1)
        except Exception as e:  # e.g. Ray unreachable: the job fails, saying why
            log.exception("job %s: could not start", job.id)
            self.queue.finish(job.id, self.worker_id, "failed", None, f"could not start: {e}")
            self.queue.set_run_status(job.run_id, "failed")
            return
        self._handles[job.id] = handle
        self.queue.mark_launched(
            job.id, self.worker_id, pid=handle.pid, external_id=handle.external_id, log_path=rel
        )
        self.queue.set_run_status(job.run_id, "running")
        self._register_log(handle)
        log.info("job %s: attempt %d started (run %s)", job.id, job.attempts, job.run_id)

    def _reap(self) -> None:
        for handle in list(self._handles.values()):
            outcome = self.executor.poll(handle)
            if outcome is not None:
                self._finish(handle, outcome)

    def _follow_requests(self) -> None:
        """Signal attempts whose job was cancelled; drop those another scheduler took over."""
        if not self._handles:
            return
        now = time.monotonic()
        owners = self.queue.owners(list(self._handles))
        for job_id, handle in list(self._handles.items()):
            state, worker = owners.get(job_id, (None, None))
            if state not in ACTIVE or worker != self.worker_id:
                # Our heartbeats were late and recovery elsewhere requeued the job: stop this
                # copy so that only one trainer ever writes the run.
                log.warning("job %s: no longer ours (%s, %s); stopping it", job_id, state, worker)
                self.executor.kill(handle)
                del self._handles[job_id]
                continue
            if state == "cancelling" and handle.cancel_sent is None:
                self.executor.cancel(handle)
                handle.cancel_sent = now
            elif (
                handle.cancel_sent
                and not handle.killed
                and now - handle.cancel_sent > self.cancel_grace
            ):
                log.warning(
                    "job %s: still running %gs after SIGTERM; killing", job_id, self.cancel_grace
                )
                self.executor.kill(handle)
                handle.killed = True

    # ---- outcomes ----------------------------------------------------------------------------
    def _finish(self, handle: Handle, outcome: Outcome, requeue: bool = False) -> None:
        """Record how an attempt ended, in the job and (if the trainer could not) in its run.

        `requeue`: the scheduler itself stopped the attempt (shutdown), so unless it had already
        succeeded the job goes back to the queue to resume on the next start.
        """
        self._handles.pop(handle.job_id, None)
        run_status = self._current_run_status(handle.run_id)
        state = verdict(outcome, run_status, handle.cancel_sent is not None and not requeue)
        if requeue and state != "succeeded":
            reason = "requeued: the scheduler stopped; resumes from its last checkpoint"
            if self.queue.requeue(handle.job_id, self.worker_id, reason):
                self.queue.set_run_status(handle.run_id, "queued")
            self._register_log(handle)
            return
        error = None
        if state == "failed":
            error = (
                outcome.message
                or last_error_line(handle.log_file)
                or describe_exit(outcome.exit_code)
            )
        elif state == "cancelled" and (handle.killed or handle.abandoned):
            error = (
                outcome.message or f"killed: still running {self.cancel_grace:g} s after SIGTERM"
            )
        if self.queue.finish(handle.job_id, self.worker_id, state, outcome.exit_code, error):
            log.info("job %s: %s (%s)", handle.job_id, state, describe_exit(outcome.exit_code))
            if run_status != state:
                self.queue.set_run_status(handle.run_id, state)
        self._register_log(handle)

    def _shutdown(self) -> None:
        """SIGTERM every local attempt; user-cancelled ones end cancelled, the rest are requeued."""
        if self.executor.keeps_running or not self._handles:
            return  # Ray attempts carry on; the next scheduler re-attaches to them
        pending = dict(self._handles)
        owners = self.queue.owners(list(pending))
        user_cancelled = {i for i, (state, _) in owners.items() if state == "cancelling"}
        for h in pending.values():
            h.cancel_sent = time.monotonic() if h.job_id in user_cancelled else None
            self.executor.cancel(h)
        deadline = time.monotonic() + self.cancel_grace
        while pending:
            for job_id, h in list(pending.items()):
                outcome = self.executor.poll(h)
                if outcome is None and time.monotonic() > deadline:
                    self.executor.kill(h)
                    h.killed = True
                    outcome = Outcome(-9)
                if outcome is not None:
                    del pending[job_id]
                    self._finish(h, outcome, requeue=job_id not in user_cancelled)
            time.sleep(0.1)

    def _current_run_status(self, run_id: int) -> str | None:
        try:
            return self.store.get_run(run_id).status
        except NotFound:
            return None

    def _register_log(self, handle: Handle) -> None:
        """(Re)register the log file as the run's artifact, with its current size."""
        if not handle.log_file.is_file():
            return
        rel = log_relpath(handle.job_id, handle.attempt)
        meta = {"job_id": handle.job_id, "attempt": handle.attempt}
        with contextlib.suppress(NotFound):
            self.store.save_artifact(handle.run_id, handle.log_file, rel, kind="log", metadata=meta)


def verdict(outcome: Outcome, run_status: str | None, cancel_requested: bool) -> str:
    """The job's final state from the exit code, the run's own final status and the request."""
    if outcome.status in ENDED_STATES:
        state = outcome.status
    elif outcome.exit_code == 0:
        # exit 0 after SIGTERM is the trainer's "cancelled"; it says so in the run's status
        state = run_status if run_status in ENDED_STATES and run_status != "failed" else "succeeded"
    else:
        state = "failed"
    if cancel_requested and state != "succeeded":
        state = "cancelled"
    return state


def build_target(settings: Settings) -> TrainerTarget:
    """Trainers write straight to the database unless ANYCOST_JOB_TRACKING_URI says otherwise."""
    uri = settings.job_tracking_uri or settings.database_url
    return TrainerTarget(tracking_uri=uri, data_dir=str(settings.data_dir))


def build_scheduler(
    settings: Settings, store: Store, executor: str | None = None
) -> Scheduler | None:
    """The scheduler the settings ask for; None when the executor is "off"."""
    from backend.settings import REPO_ROOT

    kind = executor or settings.executor
    if kind == "off":
        return None
    target = build_target(settings)
    if kind == "ray":
        from backend.jobs.ray import RayExecutor

        ex: Executor = RayExecutor(
            target, address=settings.ray_address, python=settings.ray_python,
            stop_grace_s=settings.cancel_grace,
        )  # fmt: skip
    else:
        from backend.jobs.local import LocalExecutor

        ex = LocalExecutor(target, cwd=REPO_ROOT)
    return Scheduler(
        store, ex, max_jobs=settings.max_jobs, poll_interval=settings.scheduler_poll_interval,
        heartbeat_interval=settings.heartbeat_interval, lost_after=settings.lost_after,
        cancel_grace=settings.cancel_grace, on_lost=settings.on_lost,
    )  # fmt: skip
