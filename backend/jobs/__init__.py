"""Training jobs: a scheduler that claims queued jobs (the queue itself is storage/jobs.py) and
the executors that start trainer processes (`local`: subprocesses; `ray`: Ray job submission).

The backend never imports torch: a job is a validated `trainer.config.TrainConfig` (torch-free)
that an executor turns into a `python -m trainer … --run-id N` command line.
"""
