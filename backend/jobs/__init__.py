"""Training jobs: a persistent queue in the store, a scheduler that claims and runs them, and the
executors that start trainer processes (`local`: subprocesses; `ray`: Ray job submission).

The backend never imports torch: a job is a validated `trainer.config.TrainConfig` (torch-free)
that an executor turns into a `python -m trainer … --run-id N` command line.
"""

from backend.jobs.queue import ACTIVE, ENDED_STATES, JOB_STATES, JobQueue, JobView

__all__ = ["ACTIVE", "ENDED_STATES", "JOB_STATES", "JobQueue", "JobView"]
