"""What every importer shares: the import id that makes a second import skip a run, the
filter-language quoting it is looked up with, and the summary printed at the end."""

from __future__ import annotations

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

    def lines(self) -> list[str]:
        out = [f"imported {name} as run {rid} ({points} points)" for name, rid, points in
               self.imported]  # fmt: skip
        out += [f"skipped {name}: already imported as run {rid}" for name, rid in self.skipped]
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


def present(params: dict) -> dict:
    """The params that have a value (an unknown start time is left out, not stored as null)."""
    return {k: v for k, v in params.items() if v is not None}
