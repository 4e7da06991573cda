"""`anycost import mlflow --tracking-uri URI`: MLflow's experiments and runs, with their params,
tags, status and full metric histories, read through MLflow's own client, so every store it
reads works: a tracking server (http://…), a database (sqlite:///mlflow.db, postgresql://…) or a
`mlruns` directory. The client is an optional dependency: `uv pip install mlflow-skinny`.

Mapping: MLflow's params → config (text, as MLflow keeps them; numbers still filter as
numbers); user tags `k=v` → tags `k:v`; the run's note (`mlflow.note.content`) → notes; its
other system tags (`mlflow.user`, `mlflow.source.name`, …) → params `mlflow.*`; FINISHED →
succeeded, FAILED → failed, KILLED → killed, and a run MLflow still calls RUNNING or SCHEDULED →
killed (it cannot end here). Deleted runs and experiments are left out.
"""

from __future__ import annotations

import os
from typing import Any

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
from storage.limits import MAX_TAG_LENGTH, MAX_TAGS
from storage.tracker import Tracker, redact_uri

TAG = "imported:mlflow"
STATUS = {"FINISHED": "succeeded", "FAILED": "failed", "KILLED": "killed"}
NOTE_TAG = "mlflow.note.content"
PAGE = 1000


class MlflowMissing(RuntimeError):
    """The MLflow client is not installed."""


def _client(uri: str) -> Any:
    if "://" not in uri or uri.startswith("file:"):
        # MLflow 3 refuses its file store unless asked; reading an old `mlruns` is what we do here
        os.environ.setdefault("MLFLOW_ALLOW_FILE_STORE", "true")
    try:
        from mlflow.tracking import MlflowClient
    except ImportError:
        raise MlflowMissing(
            "reading MLflow needs its client: uv pip install mlflow-skinny"
        ) from None
    return MlflowClient(tracking_uri=uri)


def _experiments(client: Any) -> list[Any]:
    out, token = [], None
    while True:
        page = client.search_experiments(max_results=PAGE, page_token=token)
        out += list(page)
        token = getattr(page, "token", None)
        if not token:
            return out


def _runs(client: Any, experiment_id: str) -> list[Any]:
    out, token = [], None
    while True:
        page = client.search_runs([experiment_id], max_results=PAGE, page_token=token)
        out += list(page)
        token = getattr(page, "token", None)
        if not token:
            return out


def import_mlflow(uri: str, tracker: Tracker, experiments: list[str] | None = None) -> ImportReport:
    """Import the runs of every (or the named) MLflow experiment not imported before."""
    client = _client(uri)
    found = _experiments(client)
    if experiments:
        missing = set(experiments) - {e.name for e in found}
        if missing:
            raise LookupError(f"no MLflow experiment named {', '.join(sorted(missing))} at {uri}")
        found = [e for e in found if e.name in experiments]
    report = ImportReport()
    for exp in found:
        for run in _runs(client, exp.experiment_id):
            info, data = run.info, run.data
            name = f"{exp.name}/{info.run_name or info.run_id}"
            import_id = f"mlflow:{info.run_id}"
            if (before := already_imported(tracker, import_id)) is not None:
                report.skipped.append((name, before))
                continue
            user = {k: v for k, v in data.tags.items() if not k.startswith("mlflow.")}
            system = {k: v for k, v in data.tags.items() if k.startswith("mlflow.")}
            # a tag anycost cannot hold (over 200 characters, or past 100 tags) is kept as a
            # param mlflow.tag.<key> instead of failing the import
            named = [(k, f"{k}:{v}" if v else k, v) for k, v in sorted(user.items())]
            tags = [t for _, t, _ in named if len(t) <= MAX_TAG_LENGTH][: MAX_TAGS - 1]
            long = {f"mlflow.tag.{k}": v for k, t, v in named if t not in tags}
            run_id = tracker.start_run(
                name=info.run_name or info.run_id, experiment=exp.name,
                config=dict(data.params), notes=system.pop(NOTE_TAG, None), tags=[TAG, *tags],
                started_at=utc(_s(info.start_time)),
            )  # fmt: skip
            with one_run(tracker):
                tracker.log_params(present({
                    IMPORT_SOURCE: "mlflow", "import.uri": redact_uri(uri),
                    "import.status": info.status, "import.start_time": iso(_s(info.start_time)),
                    "import.end_time": iso(_s(info.end_time)), **system, **long,
                }))  # fmt: skip
                points = 0
                for key in data.metrics:
                    history = client.get_metric_history(info.run_id, key)
                    if not storable_key(key):
                        report.dropped_keys[key] = report.dropped_keys.get(key, 0) + len(history)
                        continue
                    for m in history:
                        tracker.log_metrics({key: m.value}, max(int(m.step), 0),
                                            wall_time=_s(m.timestamp))  # fmt: skip
                        points += 1
                # an end before the start (a clock that jumped) would be refused: then "now"
                ok = info.start_time and info.end_time and info.end_time >= info.start_time
                ended = utc(_s(info.end_time)) if ok else None
                complete(tracker, import_id, STATUS.get(info.status, "killed"), ended)
            report.imported.append((name, run_id, points))
    return report


def _s(ms: int | None) -> float | None:
    return ms / 1000 if ms else None
