"""CSV exports: the runs table (with params and latest metrics) and a run's full-resolution series."""

from __future__ import annotations

from fastapi import APIRouter, Response

from backend.api.bounds import IdPath
from backend.api.deps import StoreDep
from backend.api.filters import RunFiltersDep
from backend.api.responses import csv_response
from backend.api.routes.metrics import KeysQuery, split_list

router = APIRouter(tags=["export"])

RUN_COLUMNS = (
    "id", "name", "experiment_id", "status", "task", "method", "seed", "tags",
    "created_at", "started_at", "ended_at", "notes",
)  # fmt: skip


@router.get("/runs.csv", response_class=Response)
def export_runs(filters: RunFiltersDep, store: StoreDep) -> Response:
    """The runs table as CSV: one row per run, `param.*` and `metric.*` (latest value) columns."""
    runs, _ = store.list_runs(**filters.store_kwargs())
    ids = [r.id for r in runs]
    params = store.get_params(ids) if ids else {}
    summaries = store.metric_summary(ids) if ids else {}
    param_keys = sorted({k for p in params.values() for k in p})
    metric_keys = sorted({k for s in summaries.values() for k in s})
    header = [
        *RUN_COLUMNS,
        *(f"param.{k}" for k in param_keys),
        *(f"metric.{k}" for k in metric_keys),
    ]
    rows = []
    for run in runs:
        d = run.to_dict()
        d["tags"] = ";".join(run.tags)
        p, s = params.get(run.id, {}), summaries.get(run.id, {})
        rows.append(
            [d[c] for c in RUN_COLUMNS]
            + [p.get(k) for k in param_keys]
            + [s[k]["latest"] if k in s else None for k in metric_keys]
        )
    return csv_response(header, rows, "runs.csv")


@router.get("/runs/{run_id}/metrics.csv", response_class=Response)
def export_series(run_id: IdPath, store: StoreDep, keys: KeysQuery = None) -> Response:
    """Every stored point of a run's series (not downsampled) as CSV: key, step, value, wall_time."""
    store.get_run(run_id)
    series = store.read_full(run_id, split_list(keys))

    def rows():
        for key, s in series.items():
            # float repr writes non-finite values as nan / inf / -inf, which CSV readers parse.
            for step, value, wall in zip(
                s.steps.tolist(), s.values.tolist(), s.wall_times.tolist(), strict=True
            ):
                yield key, step, value, wall

    return csv_response(("key", "step", "value", "wall_time"), rows(), f"run-{run_id}-metrics.csv")
