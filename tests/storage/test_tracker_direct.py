"""The tracking client with a direct-store URI (sqlite:///…): what a trainer process does."""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from support.patience import patient

from storage import Store
from storage.migrate import upgrade
from storage.tracker import Tracker

pytestmark = pytest.mark.timeout(120)


@pytest.fixture
def uri(tmp_path: Path) -> str:
    return f"sqlite:///{tmp_path / 'track.db'}"


def _store(uri: str, tmp_path: Path) -> Store:
    return Store(uri, tmp_path)


def test_run_params_metrics_status(uri: str, tmp_path: Path) -> None:
    tr = Tracker.from_uri(uri, batch_points=1000, flush_interval_s=60)
    run = tr.start_run(
        name="cart",
        config={"alpha": 0.001, "mpo": {"eps": 0.1}},
        task="cartpole-swingup",
        method="penalty",
        seed=2,
        tags=["t"],
    )
    assert tr.run_id == run
    tr.log_params({"net": {"width": 256}})
    for step in range(2500):
        tr.log_metrics({"train/loss": 1.0 / (step + 1), "eval/reward": step * 0.001}, step=step)
    tr.log_metrics({"critic/q": math.nan}, step=2500)
    tr.log_event("eval", {"reward": 2.5}, step=2500)
    tr.set_status("succeeded")
    tr.close()

    store = _store(uri, tmp_path)
    try:
        r = store.get_run(run)
        assert (r.name, r.task, r.method, r.seed, r.tags, r.status) == (
            "cart",
            "cartpole-swingup",
            "penalty",
            2,
            ["t"],
            "succeeded",
        )
        assert store.get_params(run) == {"alpha": "0.001", "mpo.eps": "0.1", "net.width": "256"}
        full = store.read_series([run], max_points=None)[run]
        assert full["train/loss"]["step"] == list(range(2500))
        assert full["eval/reward"]["value"][-1] == pytest.approx(2.499)
        assert full["critic/q"]["value"] == ["nan"]
        assert [e.kind for e in store.list_events(run)] == ["eval", "status"]
    finally:
        store.close()


def test_buffered_until_batch_size_or_interval_then_flush_on_close(
    uri: str, tmp_path: Path
) -> None:
    tr = Tracker.from_uri(uri, batch_points=10_000, flush_interval_s=3600)
    run = tr.start_run()
    store = _store(uri, tmp_path)
    try:
        for step in range(100):
            tr.log_metrics({"k": float(step)}, step=step)
        assert tr.pending_points() == 100
        assert store.metric_summary(run) == {}  # neither size nor time reached: buffered
        tr.close()
        assert tr.pending_points() == 0
        assert store.metric_summary(run)["k"]["count"] == 100
        with pytest.raises(RuntimeError):
            tr.log_metrics({"k": 1.0}, step=101)
        tr.close()  # a second close is harmless
    finally:
        store.close()


def test_flush_interval_sends_without_close(uri: str, tmp_path: Path) -> None:
    import time

    tr = Tracker.from_uri(uri, batch_points=10_000, flush_interval_s=0.2)
    run = tr.start_run()
    tr.log_metrics({"k": 1.0}, step=1)
    store = _store(uri, tmp_path)
    try:
        deadline = time.monotonic() + patient(10)
        while not store.metric_summary(run) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert store.metric_summary(run)["k"]["count"] == 1
    finally:
        tr.close()
        store.close()


def test_artifacts(uri: str, tmp_path: Path) -> None:
    ckpt = tmp_path / "step_1000.pt"
    ckpt.write_bytes(b"torch-bytes")
    with Tracker.from_uri(uri) as tr:
        run = tr.start_run()
        rel = tr.log_artifact(
            ckpt,
            kind="checkpoint",
            step=1000,
            metadata={"reward": 0.9},
            name="checkpoints/step_1000.pt",
        )
        assert rel == "checkpoints/step_1000.pt"
        tr.log_artifact(ckpt, kind="checkpoint", step=500, name="checkpoints/step_500.pt")
        tr.log_artifact(ckpt, kind="rollout", step=1000)  # name defaults to the file name
        arts = tr.list_artifacts(kind="checkpoint")
        assert [(a["path"], a["step"]) for a in arts] == [
            ("checkpoints/step_500.pt", 500),
            ("checkpoints/step_1000.pt", 1000),
        ]
        assert arts[1]["metadata"] == {"reward": 0.9} and arts[1]["size"] == 11
        local = tr.download_artifact("checkpoints/step_1000.pt", tmp_path / "dl")
        assert Path(local).read_bytes() == b"torch-bytes"
        # the copy lives in the run's directory under the data dir next to the database
        assert Path(local).is_relative_to(tmp_path / "runs" / str(run))


def test_attach_to_existing_run(uri: str, tmp_path: Path) -> None:
    upgrade(uri)
    store = _store(uri, tmp_path)
    try:
        job_run = store.create_run(name="from a job", status="queued").id
        with Tracker.from_uri(uri) as tr:
            assert tr.start_run(run_id=job_run) == job_run
            tr.set_status("running")
            tr.log_metrics({"k": 1.0}, step=1)
        with Tracker.from_uri(uri) as tr:  # a resumed trainer appends to the same run
            tr.start_run(run_id=job_run)
            tr.log_metrics({"k": 2.0}, step=2)
        assert store.read_series([job_run])[job_run]["k"]["value"] == [1.0, 2.0]
        assert store.get_run(job_run).status == "running"
        assert store.list_runs()[1] == 1  # no new run was created
        from storage import NotFound

        with pytest.raises(NotFound), Tracker.from_uri(uri) as tr:
            tr.start_run(run_id=9999)
    finally:
        store.close()


def test_unsupported_uri() -> None:
    with pytest.raises(ValueError, match="unsupported tracking URI"):
        Tracker.from_uri("ftp://example/x")


def test_process_exit_flushes_without_close(uri: str, tmp_path: Path) -> None:
    """A trainer that forgets close() (or returns from main) still stores its buffer at exit."""
    code = textwrap.dedent(
        f"""
        from storage.tracker import Tracker
        tr = Tracker.from_uri({uri!r}, batch_points=100_000, flush_interval_s=3600)
        run = tr.start_run(name="atexit")
        for i in range(5000):
            tr.log_metrics({{"k": float(i)}}, step=i)
        print(run)
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=patient(60),
        cwd=Path(__file__).resolve().parents[2],
    )
    assert out.returncode == 0, out.stderr
    run = int(out.stdout.strip())
    store = _store(uri, tmp_path)
    try:
        assert store.metric_summary(run)["k"]["count"] == 5000
    finally:
        store.close()


def test_close_does_not_wait_out_the_flush_interval(uri: str, tmp_path: Path) -> None:
    """close() after everything is stored must return at once. A sender thread between a send and
    its next wait can miss close()'s wake-up (a lost notify) and sleep a whole flush interval
    before noticing: every trainer exit would pay up to that long."""
    import time

    (tmp_path / "spill").mkdir()  # replay checks run between sends, widening the window
    slow = []
    for attempt in range(20):
        tr = Tracker.from_uri(uri, flush_interval_s=2.0)
        tr.start_run(name=f"close-{attempt}")
        for step in range(3):
            tr.log_metrics({"k": 1.0}, step=step)
        assert tr.flush()
        t0 = time.perf_counter()
        tr.close()
        if time.perf_counter() - t0 > 1.0:
            slow.append(round(time.perf_counter() - t0, 2))
    assert slow == [], f"close() took {slow} s (the flush interval is 2 s)"


def test_one_bad_call_does_not_lose_the_good_points(uri: str, tmp_path: Path) -> None:
    """A negative step or an empty key is refused by the store, and the store refuses whole
    batches: the client must refuse the bad call itself (ValueError on the caller's thread) or
    send it alone, not let it take the 10,000 good points buffered with it down."""
    import contextlib

    tr = Tracker.from_uri(uri)
    run = tr.start_run()
    for step in range(100):
        tr.log_metrics({"k": 1.0}, step=step)
    with contextlib.suppress(ValueError):
        tr.log_metrics({"k": 1.0}, step=-1)
    with contextlib.suppress(ValueError):
        tr.log_metrics({"": 1.0}, step=100)
    tr.close()
    store = _store(uri, tmp_path)
    try:
        assert store.metric_summary(run)["k"]["count"] == 100
    finally:
        store.close()


def test_database_outage_is_retried_not_dropped(pg_databases, tmp_path: Path) -> None:
    """With a postgresql:// URI the database can go away (a restart, a failover): the batch
    logged meanwhile must be retried once it is back, as over HTTP, not dropped as 'rejected'."""
    import time

    import psycopg

    url = pg_databases.create()
    name = url.rsplit("/", 1)[1]
    admin = psycopg.connect(pg_databases.server_url, autocommit=True)
    tr = Tracker.from_uri(url, data_dir=tmp_path, flush_interval_s=0.1)
    try:
        run = tr.start_run()
        tr.log_metrics({"k": 1.0}, step=1)
        assert tr.flush(timeout_s=30)
        admin.execute(f'ALTER DATABASE "{name}" ALLOW_CONNECTIONS false')
        admin.execute(
            "SELECT pg_terminate_backend(pid) FROM pg_stat_activity"
            " WHERE datname = %s AND pid <> pg_backend_pid()",
            (name,),
        )
        tr.log_metrics({"k": 2.0}, step=2)
        time.sleep(1.5)  # the sender tries (and fails) while the database is away
        admin.execute(f'ALTER DATABASE "{name}" ALLOW_CONNECTIONS true')
        assert tr.flush(timeout_s=30)
    finally:
        admin.execute(f'ALTER DATABASE "{name}" ALLOW_CONNECTIONS true')
        admin.close()
        tr.close()
    store = Store(url, tmp_path)
    try:
        assert store.read_series([run])[run]["k"]["step"] == [1, 2]
    finally:
        store.close()
