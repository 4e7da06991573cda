"""Runs: create, list with filters, read one (with params and metric summary), patch, delete."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Response, status

from backend.api.bounds import IdPath
from backend.api.deps import StoreDep
from backend.api.filters import RunFiltersDep
from backend.api.schemas.runs import (
    ParamsIn,
    ParamsPublic,
    RunCreate,
    RunDetail,
    RunFacetsPublic,
    RunPublic,
    RunsPublic,
    RunUpdate,
)
from storage import Store
from storage.errors import InvalidField
from storage.protocol import RUN, RUN_PARAMS, RUNS
from storage.run_filter import MAX_FILTER_CHARS
from storage.store import ENDED

router = APIRouter(tags=["runs"])  # paths: storage/protocol.py, which the tracker calls


def run_detail(store: Store, run_id: int) -> RunDetail:
    run = store.get_run(run_id)
    return RunDetail(
        **run.to_dict(), summary=store.metric_summary(run_id), params=store.get_params(run_id),
        experiment=store.get_experiment(run.experiment_id).name,
    )  # fmt: skip


@router.post(RUNS, status_code=status.HTTP_201_CREATED)
def create_run(body: RunCreate, store: StoreDep) -> RunPublic:
    """Create a run (its config is also stored flattened as params)."""
    run = store.create_run(**body.model_dump())
    return RunPublic(**run.to_dict())


@router.get(RUNS)
def list_runs(
    filters: RunFiltersDep,
    store: StoreDep,
    summary_keys: Annotated[
        str | None,
        Query(
            max_length=MAX_FILTER_CHARS,
            description="only these metric keys in each run's summary, separated by commas "
            "(a trainer run logs ~75 keys: ~12 KB a run in full); every key when left out",
        ),
    ] = None,
) -> RunsPublic:
    """Runs matching the filters, each with the latest value of its metrics (every one, or
    those of `summary_keys`), and the metric keys the page's runs have."""
    runs, count = store.list_runs(**filters.store_kwargs())
    ids = [r.id for r in runs]
    keys = [k for k in summary_keys.split(",") if k] if summary_keys is not None else None
    summaries = store.metric_summary(ids, keys) if runs else {}
    metric_keys, last = store.metric_keys_and_last_steps(ids) if runs else ([], {})
    data = [
        RunPublic(**r.to_dict(), summary=summaries.get(r.id, {}), last_step=last.get(r.id))
        for r in runs
    ]
    return RunsPublic(data=data, count=count, metric_keys=metric_keys)


@router.get(RUNS + "/facets")  # before RUN: "facets" is not a run id
def run_facets(store: StoreDep) -> RunFacetsPublic:
    """The tasks and methods that runs have (the Runs page's filter selects)."""
    return RunFacetsPublic(**store.run_facets())


@router.get(RUN)
def get_run(run_id: IdPath, store: StoreDep) -> RunDetail:
    """One run with its params and metric summary."""
    return run_detail(store, run_id)


@router.patch(RUN)
def update_run(run_id: IdPath, body: RunUpdate, store: StoreDep) -> RunDetail:
    """Change a run's name, tags, notes or status, or archive / restore it."""
    if body.ended_at is not None and body.status not in ENDED:  # refused before any change
        raise InvalidField(f"ended_at needs an ended status ({', '.join(ENDED)})", "ended_at")
    store.update_run(run_id, tags=body.tags, notes=body.notes, name=body.name)
    if body.status is not None:
        store.set_status(run_id, body.status, body.ended_at)
    if body.archived is not None:
        store.set_archived([run_id], body.archived)
    return run_detail(store, run_id)


@router.delete(RUN, status_code=status.HTTP_204_NO_CONTENT)
def delete_run(run_id: IdPath, store: StoreDep) -> Response:
    """Delete a run with its metrics, params, events and artifact files."""
    store.delete_run(run_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.post(RUN_PARAMS)
def log_params(run_id: IdPath, body: ParamsIn, store: StoreDep) -> ParamsPublic:
    """Add or overwrite params (nested dicts flattened with '.')."""
    store.log_params(run_id, body.params)
    return ParamsPublic(params=store.get_params(run_id))


@router.get(RUN_PARAMS)
def get_params(run_id: IdPath, store: StoreDep) -> ParamsPublic:
    """A run's params as stored (text values)."""
    return ParamsPublic(params=store.get_params(run_id))
