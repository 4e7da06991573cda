"""Migrations bring an empty database to the current schema, idempotently; SQLite pragmas hold."""

from __future__ import annotations

from pathlib import Path

import pytest
from alembic.script import ScriptDirectory
from sqlalchemy import create_engine, inspect, text

from storage import Store
from storage.db import normalize_url
from storage.migrate import alembic_config, downgrade, upgrade
from storage.models import Base

pytestmark = pytest.mark.timeout(120)


def _head(url: str) -> str:
    return ScriptDirectory.from_config(alembic_config(url)).get_current_head()


def _state(url: str) -> tuple[set[str], str | None]:
    """(table names, alembic revision) of the database at `url`, through a plain engine."""
    engine = create_engine(normalize_url(url))
    try:
        with engine.connect() as conn:
            tables = set(inspect(conn).get_table_names())
            rev = None
            if "alembic_version" in tables:
                rev = conn.execute(text("SELECT version_num FROM alembic_version")).scalar()
            return tables, rev
    finally:
        engine.dispose()


def test_upgrade_from_empty_creates_every_table(empty_db_url: str) -> None:
    assert _state(empty_db_url)[0] == set()
    upgrade(empty_db_url)
    tables, rev = _state(empty_db_url)
    assert set(Base.metadata.tables) <= tables
    assert rev == _head(empty_db_url)


def test_upgrade_is_idempotent_and_keeps_data(empty_db_url: str, tmp_path: Path) -> None:
    upgrade(empty_db_url)
    store = Store(empty_db_url, tmp_path / "data")
    try:
        run = store.create_run(name="kept", config={"alpha": 0.001})
        store.write_batch(run.id, {"eval/reward": {"step": [1, 2], "value": [0.5, 0.7]}})
    finally:
        store.close()

    upgrade(empty_db_url)  # a second `anycost serve` start
    upgrade(empty_db_url)
    assert _state(empty_db_url)[1] == _head(empty_db_url)

    store = Store(empty_db_url, tmp_path / "data")
    try:
        assert store.get_run(run.id).name == "kept"
        assert store.get_params(run.id) == {"alpha": "0.001"}
        assert store.metric_summary(run.id)["eval/reward"]["count"] == 2
    finally:
        store.close()


def test_downgrade_to_base_then_upgrade_again(empty_db_url: str) -> None:
    upgrade(empty_db_url)
    downgrade(empty_db_url, "base")
    tables, _ = _state(empty_db_url)
    assert not (set(Base.metadata.tables) & tables)
    upgrade(empty_db_url)
    assert set(Base.metadata.tables) <= _state(empty_db_url)[0]


def test_sqlite_pragmas_on_live_connections(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'p.db'}"
    upgrade(url)
    store = Store(url, tmp_path / "data")
    try:
        for engine in (store.engine, store.write_engine):
            with engine.connect() as conn:
                assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
                assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar() >= 5000
                assert conn.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
    finally:
        store.close()
    # WAL is a property of the file: a plain sqlite3 connection sees it too
    import sqlite3

    with sqlite3.connect(tmp_path / "p.db") as raw:
        assert raw.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_sqlite_foreign_keys_are_enforced(tmp_path: Path) -> None:
    from sqlalchemy.exc import IntegrityError

    url = f"sqlite:///{tmp_path / 'fk.db'}"
    upgrade(url)
    store = Store(url, tmp_path / "data")
    try:
        with pytest.raises(IntegrityError), store.write_engine.begin() as conn:
            conn.exec_driver_sql("INSERT INTO params (run_id, key, value) VALUES (12345, 'a', '1')")
    finally:
        store.close()


def test_upgrade_to_0005_gives_existing_params_their_numbers(
    empty_db_url: str, tmp_path: Path
) -> None:
    """A store from before the filter language: its runs filter by number once upgraded."""
    upgrade(empty_db_url, "0004")
    engine = create_engine(normalize_url(empty_db_url))
    try:
        with engine.begin() as conn:
            conn.execute(text("INSERT INTO experiments (id, name, created_at) VALUES (1, 'old', "
                              "CURRENT_TIMESTAMP)"))  # fmt: skip
            for run_id in (1, 2):
                conn.execute(
                    text("INSERT INTO runs (id, experiment_id, status, config, tags, created_at, "
                         "updated_at) VALUES (:id, 1, 'succeeded', '{}', '[]', CURRENT_TIMESTAMP, "
                         "CURRENT_TIMESTAMP)"), {"id": run_id})  # fmt: skip
            conn.execute(text("INSERT INTO params (run_id, key, value) VALUES (1, 'alpha', "
                              "'1e-05'), (2, 'alpha', '0.1'), (2, 'method', 'penalty')"))  # fmt: skip
    finally:
        engine.dispose()
    upgrade(empty_db_url)
    store = Store(empty_db_url, tmp_path / "data")
    try:
        assert [r.id for r in store.list_runs(filter="params.alpha < 0.01")[0]] == [1]
        assert [r.id for r in store.list_runs(filter="params.method = penalty")[0]] == [2]
        assert store.get_run(1).archived_at is None
    finally:
        store.close()
    downgrade(empty_db_url, "0004")  # and back: the columns go, the rows stay
    assert _state(empty_db_url)[1] == "0004"
