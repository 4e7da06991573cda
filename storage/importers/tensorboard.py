"""`anycost import tensorboard DIR`: every directory under DIR that holds event files becomes a
run, with its scalars (steps and wall times as logged) and its hparams as params.

PyTorch's `SummaryWriter.add_hparams` writes the hparams (and their metrics) into a child
directory named by a timestamp; such a child, holding hparams, joins its parent's run instead of
being a run of its own, which is how TensorBoard's HParams tab pairs them too.
"""

from __future__ import annotations

from pathlib import Path

from storage.importers.common import (
    IMPORT_SOURCE,
    ImportReport,
    already_imported,
    complete,
    iso,
    one_run,
    present,
    storable_key,
    utc,
)
from storage.importers.tfevents import EVENT_FILE_MARK, EventLog, read_run_dir
from storage.tracker import Tracker

TAG = "imported:tensorboard"


def run_dirs(root: Path) -> list[Path]:
    """Directories under (and including) `root` that hold event files, sorted."""
    found = {p.parent for p in root.rglob(f"*{EVENT_FILE_MARK}*") if p.is_file()}
    return sorted(found)


def _merge(into: EventLog, child: EventLog) -> None:
    into.hparams.update(child.hparams)
    for tag, points in child.scalars.items():
        into.scalars.setdefault(tag, []).extend(points)


def collect(root: Path) -> dict[Path, EventLog]:
    """run directory → its events, hparams-only children folded into their parent run."""
    logs = {d: read_run_dir(d) for d in run_dirs(root)}
    for d in sorted(logs, key=lambda p: len(p.parts), reverse=True):
        log = logs[d]
        if d != root and d.parent in logs and log.hparams:
            _merge(logs[d.parent], log)
            del logs[d]
    return logs


def run_name(root: Path, directory: Path) -> str:
    rel = directory.relative_to(root).as_posix()
    return root.resolve().name if rel == "." else rel


def import_dir(root: Path, tracker: Tracker, experiment: str | None = None) -> ImportReport:
    """Import every run under `root` not imported before (FileNotFoundError, EventFileError)."""
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such directory")
    logs = collect(root)
    if not logs:
        raise FileNotFoundError(f"{root}: no TensorBoard event files (events.out.tfevents.*)")
    report = ImportReport()
    experiment = experiment or root.resolve().name
    for directory, log in logs.items():
        name = run_name(root, directory)
        import_id = f"tensorboard:{directory.resolve()}"
        if (before := already_imported(tracker, import_id)) is not None:
            report.skipped.append((name, before))
            continue
        run_id = tracker.start_run(name=name, experiment=experiment, config=log.hparams,
                                   tags=[TAG], started_at=utc(log.first_wall_time))  # fmt: skip
        with one_run(tracker):
            tracker.log_params(present({IMPORT_SOURCE: "tensorboard",
                                        "import.path": str(directory.resolve()),
                                        "import.first_event": iso(log.first_wall_time),
                                        "import.last_event": iso(log.last_wall_time)}))  # fmt: skip
            points = 0
            for tag, series in log.scalars.items():
                if not storable_key(tag):
                    report.dropped_keys[tag] = report.dropped_keys.get(tag, 0) + len(series)
                    continue
                for step, value, wall in series:
                    tracker.log_metrics({tag: value}, step, wall_time=wall or None)
                    points += 1
            complete(tracker, import_id, "succeeded", utc(log.last_wall_time))
        report.imported.append((name, run_id, points))
    return report
