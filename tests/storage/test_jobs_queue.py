"""The queue on a real database (SQLite, and PostgreSQL when ANYCOST_TEST_POSTGRES_URL is set):
claims are atomic across processes' connections, ordered by priority then age, and the state
changes the API makes (cancel, retry) are conditional on the state they start from."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
from support.jobs import tiny

from storage import Conflict, Store
from storage.jobs import JobQueue


def _queue(db_url: str, data_dir: Path) -> JobQueue:
    return JobQueue(Store(db_url, data_dir))


def test_two_schedulers_never_claim_the_same_job(db_url: str, data_dir: Path) -> None:
    a, b = _queue(db_url, data_dir), _queue(db_url, data_dir)  # two engines, like two backends
    ids = {a.submit(tiny(seed=i)).id for i in range(24)}
    got: dict[str, list[int]] = {"a": [], "b": []}

    def drain(name: str, q: JobQueue) -> None:
        while jobs := q.claim(f"host:{name}:0", "local", 3):
            got[name] += [j.id for j in jobs]

    threads = [threading.Thread(target=drain, args=(n, q)) for n, q in (("a", a), ("b", b))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert sorted(got["a"] + got["b"]) == sorted(ids)  # every job once, none twice
    assert not set(got["a"]) & set(got["b"])
    jobs, _ = a.list_jobs(limit=100)
    assert {j.state for j in jobs} == {"running"} and {j.attempts for j in jobs} == {1}
    for q in (a, b):
        q.store.close()


def test_claim_order_is_priority_then_fifo(db_url: str, data_dir: Path) -> None:
    q = _queue(db_url, data_dir)
    first, second = q.submit(tiny()), q.submit(tiny())
    urgent = q.submit(tiny(), priority=5)
    claimed = [j.id for j in q.claim("h:1:x", "local", 2)] + [j.id for j in q.claim("h:1:x", "local", 5)]  # fmt: skip
    assert claimed == [urgent.id, first.id, second.id]
    assert q.claim("h:1:x", "local", 5) == []
    q.store.close()


def test_cancel_and_retry_follow_the_state(db_url: str, data_dir: Path) -> None:
    q = _queue(db_url, data_dir)
    queued = q.submit(tiny())
    assert q.request_cancel(queued.id).state == "cancelled"  # never ran: ends at once
    assert q.store.get_run(queued.run_id).status == "cancelled"
    with pytest.raises(Conflict, match="already ended"):
        q.request_cancel(queued.id)

    running = q.submit(tiny())
    [claimed] = q.claim("h:1:x", "local", 1)
    assert claimed.id == running.id
    assert q.request_cancel(running.id).state == "cancelling"  # the scheduler signals it
    with pytest.raises(Conflict, match="only failed or cancelled"):
        q.retry(running.id)
    assert q.finish(running.id, "h:1:x", "cancelled", 0, None)

    again = q.retry(running.id)
    assert (again.state, again.run_id, again.attempts) == ("queued", running.run_id, 1)
    assert q.store.get_run(running.run_id).status == "queued"
    assert q.store.list_runs()[1] == 2  # a retry reuses the run
    q.store.close()


def test_finish_by_a_scheduler_that_lost_the_job_changes_nothing(
    db_url: str, data_dir: Path
) -> None:
    q = _queue(db_url, data_dir)
    job = q.submit(tiny())
    q.claim("h:1:old", "local", 1)
    assert q.requeue(job.id, "h:1:old", "requeued: test")
    q.claim("h:2:new", "local", 1)
    assert not q.finish(job.id, "h:1:old", "failed", 1, "late")  # the old owner is ignored
    current = q.get(job.id)
    assert (current.state, current.worker, current.attempts) == ("running", "h:2:new", 2)
    q.store.close()
