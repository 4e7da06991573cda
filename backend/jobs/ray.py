"""The Ray executor (ANYCOST_EXECUTOR=ray): each attempt is a Ray job, through Ray's job
submission API (`ray.job_submission.JobSubmissionClient`, the dashboard's HTTP address).

- resources: the entrypoint reserves `actors` CPUs (plus one for the learner when actors > 1) and
  one GPU when the config asks for device "cuda", so Ray places it on a node that has them;
- state: PENDING/RUNNING → running, SUCCEEDED → the run's own verdict (succeeded, or cancelled
  after a SIGTERM), FAILED → failed, STOPPED → cancelled;
- logs: the driver's log is copied into the attempt's log file in the run's directory every few
  seconds, so /api/jobs/{id}/logs reads the same file for both executors;
- cancel: `stop_job`, which sends SIGTERM to the entrypoint and SIGKILL after
  RAY_JOB_STOP_WAIT_TIME_S — set per job to the backend's grace period, so the trainer has
  the same time to checkpoint as with the local executor. A job Ray still holds PENDING cannot
  be stopped that way; after the grace period the job is recorded as cancelled anyway.

Ray attempts outlive the backend: on restart the scheduler re-attaches to them by submission id.
The tracking URI travels as an environment variable of the job (its runtime_env), not on its
command line, so a database password never shows in Ray's job list nor in /proc/PID/cmdline.
"""

from __future__ import annotations

import logging
import os
import shlex
import time
from pathlib import Path
from typing import Any

from backend.jobs.command import TrainerTarget, last_error_line, target_env, trainer_args
from backend.jobs.executor import Handle, Outcome
from storage.entities import Job

log = logging.getLogger("anycost.jobs")

LOG_REFRESH_S = 2.0
PENDING_STOP = (
    "cancelled while Ray still held it PENDING (no node had its resources); Ray fails it "
    "after RAY_JOB_START_TIMEOUT_SECONDS"
)


def entrypoint_resources(config: dict[str, Any]) -> tuple[float, float]:
    """(CPUs, GPUs) one attempt of this config needs."""
    actors = int(config.get("actors") or 1)
    cpus = actors if actors == 1 else actors + 1  # actor processes + the learner
    gpus = 1 if config.get("device") == "cuda" else 0
    return float(cpus), float(gpus)


class RayExecutor:
    name = "ray"
    keeps_running = True

    def __init__(
        self,
        target: TrainerTarget,
        *,
        address: str | None = None,
        python: str = "python",
        stop_grace_s: float = 30.0,
    ):
        self.target = target
        self.address = address
        self.python = python
        self.stop_grace_s = stop_grace_s
        self._client: Any = None
        self._last_log: dict[int, float] = {}

    @property
    def client(self) -> Any:
        if self._client is None:
            try:
                from ray.job_submission import JobSubmissionClient
            except ImportError as e:
                raise RuntimeError("the ray executor needs Ray: pip install 'anycost[ray]'") from e
            # address None: Ray reads RAY_ADDRESS itself
            self._client = JobSubmissionClient(self.address)
        return self._client

    def entrypoint(self, job: Job, resume: bool) -> str:
        assert job.run_id is not None
        args = [self.python, "-m", "trainer", *trainer_args(job.config, job.run_id, self.target, resume)]  # fmt: skip
        return "exec " + shlex.join(args)  # exec: Ray's SIGTERM reaches the trainer itself

    def start(self, job: Job, log_file: Path, resume: bool) -> Handle:
        assert job.run_id is not None
        cpus, gpus = entrypoint_resources(job.config)
        submission_id = f"anycost-job{job.id}-a{job.attempts}-{os.urandom(3).hex()}"
        env = {
            **target_env(self.target),
            "PYTHONUNBUFFERED": "1",
            "RAY_JOB_STOP_WAIT_TIME_S": str(max(1, round(self.stop_grace_s))),
        }
        if os.environ.get("ANYCOST_API_TOKEN"):
            env["ANYCOST_API_TOKEN"] = os.environ["ANYCOST_API_TOKEN"]
        self.client.submit_job(
            entrypoint=self.entrypoint(job, resume),
            submission_id=submission_id,
            runtime_env={"env_vars": env},
            entrypoint_num_cpus=cpus,
            entrypoint_num_gpus=gpus or None,
            metadata={"anycost_job": str(job.id), "anycost_run": str(job.run_id)},
        )
        log.info(
            "job %s: submitted to Ray as %s (%g CPU, %g GPU)", job.id, submission_id, cpus, gpus
        )
        return Handle(job.id, job.run_id, job.attempts, log_file, external_id=submission_id)

    def poll(self, handle: Handle) -> Outcome | None:
        from ray.job_submission import JobStatus

        if handle.abandoned:
            return Outcome(None, status="cancelled", message=PENDING_STOP)
        try:
            status = self.client.get_job_status(handle.external_id)
        except Exception as e:  # a cluster hiccup is not the job's end
            log.warning("job %s: cannot reach Ray (%s); will retry", handle.job_id, e)
            return None
        ended = status.is_terminal()
        now = time.monotonic()
        if ended or now - self._last_log.get(handle.job_id, 0.0) >= LOG_REFRESH_S:
            self._copy_logs(handle)
            self._last_log[handle.job_id] = now
        if not ended:
            return None
        self._last_log.pop(handle.job_id, None)
        info = self.client.get_job_info(handle.external_id)
        code = getattr(info, "driver_exit_code", None)
        if status == JobStatus.SUCCEEDED:
            return Outcome(0 if code is None else code)
        if status == JobStatus.STOPPED:
            return Outcome(code, status="cancelled")
        message = last_error_line(handle.log_file) or info.message
        return Outcome(1 if code is None else code, status="failed", message=message)

    def _copy_logs(self, handle: Handle) -> None:
        try:
            text = self.client.get_job_logs(handle.external_id)
        except Exception as e:
            log.debug("job %s: no Ray logs yet (%s)", handle.job_id, e)
            return
        handle.log_file.parent.mkdir(parents=True, exist_ok=True)
        tmp = handle.log_file.with_suffix(".part")
        header = f"[anycost] job {handle.job_id} attempt {handle.attempt}: Ray job {handle.external_id}\n"
        tmp.write_text(header + text)
        tmp.replace(handle.log_file)  # readers never see a half-written copy

    def cancel(self, handle: Handle) -> None:
        try:
            self.client.stop_job(handle.external_id)
        except Exception as e:  # already ended, or the cluster is away
            log.warning("job %s: Ray stop_job failed: %s", handle.job_id, e)

    def kill(self, handle: Handle) -> None:
        """Ray itself SIGKILLs RAY_JOB_STOP_WAIT_TIME_S after stop_job; ask again in case the
        first request was lost. A job still PENDING (no node has its resources) cannot be
        stopped through the job API — its supervisor never started — so stop waiting for it."""
        from ray.job_submission import JobStatus

        self.cancel(handle)
        try:
            pending = self.client.get_job_status(handle.external_id) == JobStatus.PENDING
        except Exception:
            pending = False
        if pending:
            log.warning("job %s: %s", handle.job_id, PENDING_STOP)
            handle.abandoned = True

    def attach(self, job: Job, log_file: Path) -> Handle | None:
        if not job.external_id or job.run_id is None:
            return None
        try:
            self.client.get_job_status(job.external_id)
        except Exception:  # unknown to this cluster: the attempt is lost
            return None
        return Handle(job.id, job.run_id, job.attempts, log_file, external_id=job.external_id)
