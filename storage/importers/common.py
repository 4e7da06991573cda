"""What every importer shares: the import id that makes a second import skip a run, the
filter-language quoting it is looked up with, and the summary printed at the end."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from datetime import UTC, datetime

from storage.tracker import Tracker

IMPORT_ID = "import.id"
"""param naming where a run came from (`tensorboard:/abs/dir`, `mlflow:<run id>`)"""
IMPORT_SOURCE = "import.source"


@dataclass
class ImportReport:
    imported: list[tuple[str, int, int]] = field(default_factory=list)
    """(source name, anycost run id, metric points)"""
    skipped: list[tuple[str, int]] = field(default_factory=list)
    """(source name, the run id it was imported as before)"""
    dropped_keys: dict[str, int] = field(default_factory=dict)
    """metric key → points left out because anycost cannot store that key (blank, > 250 chars)"""

    def lines(self) -> list[str]:
        out = [f"imported {name} as run {rid} ({points} points)" for name, rid, points in
               self.imported]  # fmt: skip
        out += [f"skipped {name}: already imported as run {rid}" for name, rid in self.skipped]
        out += [f"left out {n} points of the metric {key[:60]!r}: a key must be 1–250 characters"
                for key, n in self.dropped_keys.items()]  # fmt: skip
        n, s = len(self.imported), len(self.skipped)
        out.append(f"{n} run{'s' * (n != 1)} imported, {s} already there")
        return out


def quoted(text: str) -> str:
    """A value for the filter language, quoted whatever it holds."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def already_imported(tracker: Tracker, import_id: str) -> int | None:
    """The run an earlier import made of this source run, if any."""
    found = tracker.find_runs(f"params.{IMPORT_ID} = {quoted(import_id)}")
    return int(found[0]["id"]) if found else None


def iso(seconds: float | None) -> str | None:
    return datetime.fromtimestamp(seconds, UTC).isoformat() if seconds else None


def utc(seconds: float | None) -> datetime | None:
    """A source's Unix time as the run's started_at / ended_at (None: unknown, so now)."""
    return datetime.fromtimestamp(seconds, UTC) if seconds else None


def present(params: dict) -> dict:
    """The params that have a value (an unknown start time is left out, not stored as null)."""
    return {k: v for k, v in params.items() if v is not None}


MAX_KEY = 250


def storable_key(key: str) -> bool:
    """Whether the store takes `key` as a metric key (the tracker's own check)."""
    return bool(key.strip()) and len(key) <= MAX_KEY


@contextmanager
def one_run(tracker: Tracker) -> Iterator[None]:
    """An import of one run: an error (or Ctrl-C) midway marks the run failed before it goes on
    up, so a half-imported run is never left `running` (and, having no import.id yet, the next
    import brings it in again in full)."""
    try:
        yield
    except BaseException:
        with suppress(Exception):
            tracker.set_status("failed")
        raise


def complete(
    tracker: Tracker, import_id: str, status: str, ended_at: datetime | None = None
) -> None:
    """End an imported run: its status (which sends its points first) and its original end time
    when the source has one, then its import.id, last, so that only a run imported in full is
    skipped by the next import."""
    tracker.set_status(status, ended_at)
    tracker.log_params({IMPORT_ID: import_id})
