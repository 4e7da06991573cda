"""Copies of a migrated SQLite database: tests/conftest.py migrates one file per session
(`migrated_sqlite`) and each test that needs a fresh database gets a copy of it."""

from __future__ import annotations

import sqlite3
from contextlib import closing
from pathlib import Path


def copy_sqlite(source: Path, dest: Path) -> str:
    """Copy the database `source` to `dest` with SQLite's online backup (a consistent copy
    whatever journal files lie beside the source); the copy's URL."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    with closing(sqlite3.connect(source)) as src, closing(sqlite3.connect(dest)) as dst:
        src.backup(dst)
    return f"sqlite:///{dest}"
