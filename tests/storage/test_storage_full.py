"""A full or read-only store is told apart from a busy one, and the tracking client stops retrying.

A busy database clears in a second (503 + Retry-After: the client retries); a full disk does not
(507: the client keeps its points in its local spill file, says so once, and sends them after the
next write that succeeds).
"""

from __future__ import annotations

import logging
import sqlite3
from pathlib import Path

import psycopg.errors
import pytest
from support.fsfaults import small_disk

from storage import Store
from storage.errors import storage_full_reason
from storage.tracker import Tracker

pytestmark = pytest.mark.timeout(120)


def test_full_and_read_only_errors_are_recognised(tmp_path: Path) -> None:
    db = tmp_path / "ro.db"
    sqlite3.connect(db).execute("CREATE TABLE t (x)").connection.commit()
    ro = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    with pytest.raises(sqlite3.OperationalError) as e:
        ro.execute("INSERT INTO t VALUES (1)")
    assert "read" in storage_full_reason(e.value)
    assert "disk is full" in storage_full_reason(psycopg.errors.DiskFull("could not extend file"))
    assert "no space" in storage_full_reason(OSError(28, "No space left on device"))
    # a busy or unreachable database is not "full": it is worth retrying
    assert storage_full_reason(sqlite3.OperationalError("database is locked")) is None
    assert storage_full_reason(psycopg.errors.AdminShutdown("terminating")) is None


@pytest.mark.slow  # a real `anycost serve`
def test_the_tracker_spills_on_507_warns_once_and_sends_later(
    start_server, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    with small_disk(tmp_path / "disk", size=16 << 20) as disk:
        server = start_server(data_dir=disk.path / "data")
        tracker = Tracker.from_uri(server.url, data_dir=tmp_path / "client", batch_points=10_000)
        run = tracker.start_run()
        disk.fill()
        caplog.set_level(logging.WARNING, logger="anycost.tracker")
        for step in range(30_000):
            tracker.log_metrics({"train/loss": 0.5}, step=step)
        assert tracker.flush(timeout_s=30), "the tracker kept retrying a full server"
        # SQLite may fit a first batch in pages it already has; the rest waits locally
        assert tracker.points_spilled >= 10_000
        assert tracker.points_sent + tracker.points_spilled == 30_000
        warnings = [r for r in caplog.records if "507" in r.getMessage()]
        assert len(warnings) == 1 and "kept in" in warnings[0].getMessage()
        assert list((tmp_path / "client" / "spill").glob(f"run-{run}-*.jsonl"))

        disk.free()
        tracker.log_metrics({"train/loss": 0.25}, step=30_000)
        tracker.close()  # the successful write replays the spilled batches
        store = Store(server.database_url, server.data_dir)
        try:
            assert store.metric_summary(run)["train/loss"]["count"] == 30_001
        finally:
            store.close()
        server.stop()
