"""Migration 0004 gives runs, artifacts, jobs and sweeps SQLite AUTOINCREMENT without losing a row.

Rebuilding `runs` drops the old table; with foreign keys on that would cascade to every metric,
param, artifact and event of every run (storage.migrate turns them off for the migration).
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

from sqlalchemy import func, insert, select

from storage import Store, models
from storage.migrate import downgrade, upgrade


def test_upgrade_from_0003_keeps_every_row_and_ids_are_never_reused(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'old.db'}"
    upgrade(url)  # rows written by today's store, then the schema taken back to before 0004
    store = Store(url, tmp_path / "data")
    try:
        runs = [store.create_run(name=f"r{i}", config={"alpha": i}).id for i in range(3)]
        store.write_batch(runs[2], {"loss": {"step": [1, 2], "value": [0.5, 0.25]}})
        store.log_event(runs[2], "note", {"text": "kept"})
        store.save_artifact(runs[2], b"weights", "ckpt.pt", "checkpoint")
        with store.write_engine.begin() as conn:
            conn.execute(insert(models.Job).values(run_id=runs[2], config={}, state="succeeded"))
    finally:
        store.close()
    downgrade(url, "0003")
    with sqlite3.connect(tmp_path / "old.db") as db:  # 0003's tables: no AUTOINCREMENT
        assert (
            "AUTOINCREMENT"
            not in db.execute("SELECT sql FROM sqlite_master WHERE name = 'runs'").fetchone()[0]
        )

    upgrade(url)
    store = Store(url, tmp_path / "data")
    try:
        assert store.metric_summary(runs[2])["loss"]["count"] == 2
        assert store.get_params(runs[2]) == {"alpha": "2"}
        assert [e.kind for e in store.list_events(runs[2])] == ["note", "artifact"]
        assert [a.path for a in store.list_artifacts(runs[2])] == ["ckpt.pt"]
        with store.engine.connect() as conn:
            assert conn.execute(select(models.Job.run_id)).scalar_one() == runs[2]
            assert conn.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
        art = store.list_artifacts(runs[2])[0].id
        store.delete_run(runs[2])  # the newest run: without AUTOINCREMENT SQLite reuses its id
        new = store.create_run().id
        assert new > runs[2]
        assert store.save_artifact(new, b"x", "a.bin", "file").id > art
        with store.engine.connect() as conn:
            assert conn.execute(select(func.count()).select_from(models.MetricChunk)).scalar() == 0
    finally:
        store.close()
