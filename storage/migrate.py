"""Alembic migrations, driven from code: `upgrade(url)` brings any database to the current schema."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from alembic import command
from alembic.config import Config

from storage.db import make_engine, normalize_url

MIGRATIONS = Path(__file__).parent / "migrations"


def alembic_config(url: str) -> Config:
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.set_main_option("sqlalchemy.url", normalize_url(url).replace("%", "%%"))
    return cfg


def _run(url: str, action: Callable[[Config, str], None], revision: str) -> None:
    engine = make_engine(url, for_writes=True)  # SQLite: hold the write lock for the whole run
    try:
        with engine.connect() as conn:
            sqlite = conn.dialect.name == "sqlite"
            if sqlite:
                # SQLite's procedure for rebuilding a table (batch migrations): foreign keys off,
                # set outside any transaction (inside one the pragma is ignored), or dropping a
                # parent table cascades to its children. Checked again before the commit.
                dbapi = conn.connection.dbapi_connection
                assert dbapi is not None  # only an invalidated connection has none
                dbapi.execute("PRAGMA foreign_keys=OFF")
            with conn.begin():
                cfg = alembic_config(url)
                cfg.attributes["connection"] = conn
                action(cfg, revision)
                if sqlite and conn.exec_driver_sql("PRAGMA foreign_key_check").first():
                    raise RuntimeError(f"migration left rows with dangling foreign keys in {url}")
    finally:
        engine.dispose()


def upgrade(url: str, revision: str = "head") -> None:
    """Create or upgrade the schema (idempotent; safe to call on every start)."""
    _run(url, command.upgrade, revision)


def downgrade(url: str, revision: str = "base") -> None:
    _run(url, command.downgrade, revision)
