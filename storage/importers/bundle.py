"""Import a run bundle (storage/run_bundle.py) as a finished run: its fields, params, every metric
point, its events and its files, so that every view of the dashboard shows it as it was.

Wall times are shifted so that the run's last point is the moment of the import (a demo
imported today reads as trained today, its durations kept). Importing the same bundle again
skips it (its import.id, written last: storage/importers/common.py).
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

from storage.importers.common import (
    IMPORT_SOURCE,
    ImportReport,
    already_imported,
    complete,
    one_run,
    utc,
)
from storage.run_bundle import read_bundle
from storage.tracker import Tracker


def bundle_id(root: Path) -> str:
    """`bundle:<name>@<first 12 hex of run.json's and metrics.npz's sha256>`: the same bundle
    (wherever it was copied) is imported once; a retrained one is a new run."""
    h = hashlib.sha256()
    for name in ("run.json", "metrics.npz"):
        h.update((root / name).read_bytes())
    return f"bundle:{root.resolve().name}@{h.hexdigest()[:12]}"


def import_bundle(root: Path, tracker: Tracker, tags: tuple[str, ...] = ()) -> ImportReport:
    """Import the bundle at `root` unless it was imported before (BundleError: not a bundle)."""
    bundle = read_bundle(root)
    report = ImportReport()
    run = bundle.run
    name = run["name"] or root.name
    import_id = bundle_id(root)
    if (before := already_imported(tracker, import_id)) is not None:
        report.skipped.append((name, before))
        return report
    last = max((float(w[-1]) for _, _, w in bundle.series.values() if len(w)), default=0.0)
    shift = time.time() - last
    at = lambda s: utc(shift + s) if isinstance(s, (int, float)) else None  # noqa: E731
    run_id = tracker.start_run(
        name=name, experiment=run["experiment"] or "default", config=run["config"] or {},
        task=run["task"], method=run["method"], seed=run["seed"],
        tags=[*(run["tags"] or []), *(t for t in tags if t not in (run["tags"] or []))],
        notes=run["notes"], started_at=at(run.get("started_s")),
    )  # fmt: skip
    with one_run(tracker):
        tracker.log_params({**bundle.params, IMPORT_SOURCE: "bundle"})
        points = 0
        for key, (steps, values, walls) in bundle.series.items():
            for step, value, wall in zip(steps.tolist(), values.tolist(), walls.tolist(),
                                         strict=True):  # fmt: skip
                tracker.log_metrics({key: value}, step, wall_time=wall + shift)
                points += 1
        tracker.flush(timeout_s=tracker.call_timeout_s)
        for event in bundle.events:
            tracker.log_event(event["kind"], event.get("payload") or {}, event.get("step"))
        for art in bundle.artifacts:
            tracker.log_artifact(
                bundle.file(art["path"]), kind=art["kind"], step=art.get("step"),
                metadata=art.get("metadata") or {}, name=art["path"],
            )  # fmt: skip
        complete(tracker, import_id, "succeeded", at(run.get("ended_s")))
    report.imported.append((name, run_id, points))
    return report
