"""Jobs: submit a typed training config, list and read jobs, cancel, retry, read and follow logs."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Annotated, Any

import orjson
from fastapi import APIRouter, Depends, Query, Request, status
from fastapi.exceptions import RequestValidationError
from fastapi.sse import EventSourceResponse, ServerSentEvent
from starlette.concurrency import run_in_threadpool

from backend.api.bounds import MAX_RUN_IDS_CHARS, IdPath, IdQuery, Offset, parse_ids
from backend.api.deps import StoreDep
from backend.api.errors import field_error
from backend.api.schemas.jobs import JobCreate, JobPublic, JobsPublic, LogsPublic
from backend.jobs.command import tail_lines
from backend.jobs.runtime import JobsRuntime
from backend.jobs.validation import stored_config, validate_config
from storage import NotFound, Store
from storage.entities import JOB_STATES, Job
from trainer.config import TrainConfig

router = APIRouter(prefix="/jobs", tags=["jobs"])

LOG_POLL_S = 0.5
MAX_TAIL = 10_000


def get_jobs(request: Request) -> JobsRuntime:
    return request.app.state.jobs


JobsDep = Annotated[JobsRuntime, Depends(get_jobs)]


def _public(jobs: JobsRuntime, job: Job) -> JobPublic:
    return JobPublic(**jobs.public([job])[0])


@router.get("/schema")
def config_schema() -> dict[str, Any]:
    """The JSON schema of a job's config (TrainConfig), for launch forms."""
    return TrainConfig.model_json_schema()


@router.post("", status_code=status.HTTP_201_CREATED)
def submit_job(body: JobCreate, jobs: JobsDep) -> JobPublic:
    """Validate a training config and queue it (422 names the field and the allowed values)."""
    cfg = validate_config(body.config)
    job = jobs.submit(
        stored_config(cfg), experiment=body.experiment, name=body.name, tags=body.tags,
        priority=body.priority,
    )  # fmt: skip
    jobs.wake()
    return _public(jobs, job)


@router.get("")
def list_jobs(
    jobs: JobsDep,
    state: Annotated[str | None, Query(description="comma-separated states")] = None,
    experiment_id: IdQuery = None,
    sweep_id: IdQuery = None,
    run_id: IdQuery = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    offset: Offset = 0,
    run_ids: Annotated[
        str | None,
        Query(
            max_length=MAX_RUN_IDS_CHARS,
            description="only the jobs of these runs: ids separated by commas (the runs table "
            "asks for its page's)",
        ),
    ] = None,
) -> JobsPublic:
    """Jobs, newest first, filtered by state, experiment, sweep or run(s)."""
    ids = parse_ids([i for i in run_ids.split(",") if i.strip()], "run_ids") if run_ids else None
    states = [s for s in (state or "").split(",") if s] or None
    for s in states or ():
        if s not in JOB_STATES:
            msg = f"unknown state {s!r}; allowed: {', '.join(JOB_STATES)}"
            raise RequestValidationError(field_error(["query", "state"], msg))
    found, count = jobs.queue.list_jobs(
        states, experiment_id, sweep_id, run_id, limit, offset, run_ids=ids
    )
    return JobsPublic(data=[JobPublic(**j) for j in jobs.public(found)], count=count)


@router.get("/{job_id}")
def get_job(job_id: IdPath, jobs: JobsDep) -> JobPublic:
    """One job with its progress (steps done/total, steps/s, ETA), exit code and error."""
    return _public(jobs, jobs.queue.get(job_id))


@router.post("/{job_id}/cancel")
def cancel_job(job_id: IdPath, jobs: JobsDep) -> JobPublic:
    """Cancel: a queued job ends at once; a running one gets SIGTERM and checkpoints (409 if ended)."""
    job = jobs.queue.request_cancel(job_id)
    jobs.wake()
    return _public(jobs, job)


@router.post("/{job_id}/retry")
def retry_job(job_id: IdPath, jobs: JobsDep) -> JobPublic:
    """Queue a failed or cancelled job again; it resumes its run from the last checkpoint."""
    job = jobs.queue.retry(job_id)
    jobs.wake()
    return _public(jobs, job)


def _log_file(store: Store, job: Job) -> Path | None:
    if job.run_id is None or job.log_path is None:
        return None
    return store.files.resolve(job.run_id, job.log_path)


@router.get("/{job_id}/logs")
def job_logs(
    job_id: IdPath,
    jobs: JobsDep,
    store: StoreDep,
    tail: Annotated[int, Query(ge=1, le=MAX_TAIL)] = 200,
) -> LogsPublic:
    """The last `tail` lines of the current attempt's log (stdout and stderr)."""
    job = jobs.queue.get(job_id)
    path = _log_file(store, job)
    lines = tail_lines(path, tail) if path else []
    return LogsPublic(job_id=job.id, attempt=job.attempts, path=job.log_path, lines=lines)


def _existing_job(job_id: int, jobs: JobsDep) -> Job:
    """404 before the stream starts, not an error in the middle of it."""
    return jobs.queue.get(job_id)


@router.get("/{job_id}/logs/stream", response_class=EventSourceResponse)
async def stream_logs(
    request: Request,
    job: Annotated[Job, Depends(_existing_job)],
    jobs: JobsDep,
    store: StoreDep,
    tail: Annotated[int, Query(ge=0, le=MAX_TAIL)] = 100,
) -> AsyncIterator[ServerSentEvent]:
    """Follow the log live: `log` events {"attempt", "lines"}, then `end` {"state"} when it ends."""
    follower = _LogFollower(store, job, tail)
    while not await request.is_disconnected():
        try:
            job = await run_in_threadpool(jobs.queue.get, job.id)
        except NotFound:
            return
        lines = await run_in_threadpool(follower.read, job)
        if lines:
            yield ServerSentEvent(event="log", raw_data=_json({"attempt": follower.attempt, "lines": lines}))  # fmt: skip
        elif job.ended:
            yield ServerSentEvent(event="end", raw_data=_json({"state": job.state, "exit_code": job.exit_code, "error": job.error}))  # fmt: skip
            return
        await asyncio.sleep(LOG_POLL_S)


def _json(obj: Any) -> str:
    return orjson.dumps(obj).decode()


class _LogFollower:
    """Reads what was appended to the current attempt's log since the last read (whole lines)."""

    def __init__(self, store: Store, job: Job, tail: int):
        self.store, self.tail = store, tail
        self.attempt, self.pos, self.first = job.attempts, 0, True

    def read(self, job: Job) -> list[str]:
        if job.attempts != self.attempt:  # a retry or a recovery started a new log file
            self.attempt, self.pos, self.first = job.attempts, 0, False
        path = _log_file(self.store, job)
        if path is None or not path.is_file():
            return []
        if self.first:  # start with the tail, like `tail -n N -f`
            self.first = False
            self.pos = path.stat().st_size
            return tail_lines(path, self.tail) if self.tail else []
        with open(path, "rb") as f:
            f.seek(self.pos)
            data = f.read(1 << 20)
        end = data.rfind(b"\n") + 1  # hold back a line still being written
        self.pos += end
        return data[:end].decode("utf-8", "replace").splitlines()
