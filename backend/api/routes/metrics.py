"""Metrics: batch writes (the hot path) and columnar, server-downsampled reads.

POST bodies are parsed by orjson and handed to Store.write_batch as they are: validating 10,000
points through pydantic models would cost more than storing them. The store validates the batch
and names the offending field; errors.py turns that into a 422.
"""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal

import orjson
from fastapi import APIRouter, Header, Query, Request
from fastapi.exceptions import RequestValidationError
from starlette.concurrency import run_in_threadpool

from backend.api.bounds import IdPath, parse_ids
from backend.api.deps import SettingsDep, StoreDep
from backend.api.errors import BodyTooLarge, field_error
from backend.api.responses import OrjsonResponse
from backend.api.schemas.metrics import (
    MetricKeysPublic,
    MetricsRewind,
    MetricsRewound,
    MetricSummary,
    MetricsWritten,
    MultiRunSeriesPublic,
    RunSeriesPublic,
)
from storage import MAX_BATCH_POINTS, NotFound, Store
from storage.protocol import RUN_METRICS, RUN_METRICS_REWIND
from storage.series import MAX_STEP

router = APIRouter(tags=["metrics"])

KeysQuery = Annotated[
    list[str] | None, Query(description="metric keys, comma-separated or repeated; all if omitted")
]
XQuery = Annotated[Literal["step", "wall_time"], Query(description="the x axis to downsample on")]
AfterStepQuery = Annotated[
    int | None, Query(ge=-1, le=MAX_STEP, description="only points with step > this")
]
MaxPointsQuery = Annotated[
    int, Query(ge=4, le=1_000_000, description="downsample each series to at most this many points")
]


def split_list(values: list[str] | None) -> list[str] | None:
    """`?keys=a,b&keys=c` → ["a", "b", "c"]; None when nothing was given."""
    if not values:
        return None
    out = [v.strip() for raw in values for v in raw.split(",") if v.strip()]
    return out or None


async def read_body(request: Request, limit: int) -> bytes:
    """The request body, refusing (413) anything over `limit` bytes before buffering it all."""
    declared = request.headers.get("content-length")
    if declared and declared.isdigit() and int(declared) > limit:
        raise BodyTooLarge(limit)
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise BodyTooLarge(limit)
        chunks.append(chunk)
    return b"".join(chunks)


def parse_json(body: bytes) -> Any:
    """orjson first; the stdlib as a fallback, because Python's json.dumps writes NaN/Infinity."""
    try:
        return orjson.loads(body)
    except orjson.JSONDecodeError as e:
        try:
            return json.loads(body)
        except (ValueError, RecursionError):  # RecursionError: nested past the parser's depth
            raise RequestValidationError(
                field_error(["body"], f"body is not valid JSON: {e}", "json_invalid")
            ) from None


def _parse_and_write(store: Store, run_id: int, body: bytes, batch_id: str | None) -> int:
    return store.write_batch(run_id, parse_json(body), batch_id=batch_id)


@router.post(
    RUN_METRICS,
    openapi_extra={
        "requestBody": {
            "required": True,
            "description": (
                'Columnar `{"<key>": {"step": [...], "value": [...], "wall_time": [...]}}` or rows '
                '`[{"key", "step", "value", "wall_time"}]`; values may be "nan", "inf", "-inf"; '
                f"at most {MAX_BATCH_POINTS} points per request (413 beyond)."
            ),
            "content": {"application/json": {"schema": {"type": ["object", "array"]}}},
        }
    },
)
async def write_metrics(
    run_id: IdPath,
    request: Request,
    store: StoreDep,
    settings: SettingsDep,
    idempotency_key: Annotated[
        str | None,
        Header(min_length=1, max_length=64, description="repeat it on retries: stored once"),
    ] = None,
) -> MetricsWritten:
    """Store a batch of points in one transaction; nothing is stored if any point is invalid."""
    body = await read_body(request, settings.max_body_bytes)
    # Parsing and the SQL both run in a worker thread so the event loop keeps serving.
    written = await run_in_threadpool(_parse_and_write, store, run_id, body, idempotency_key)
    return MetricsWritten(written=written)


@router.post(RUN_METRICS_REWIND)
def rewind_metrics(run_id: IdPath, body: MetricsRewind, store: StoreDep) -> MetricsRewound:
    """Drop the run's points after a step, for a trainer resumed from its checkpoint there: it
    logs those steps again, so each is stored once. Live streams get a `resync` event."""
    return MetricsRewound(discarded=store.rewind_metrics(run_id, body.after_step))


@router.get(RUN_METRICS, response_model=RunSeriesPublic)
def read_run_metrics(
    run_id: IdPath,
    store: StoreDep,
    keys: KeysQuery = None,
    x: XQuery = "step",
    after_step: AfterStepQuery = None,
    max_points: MaxPointsQuery = 1000,
) -> Any:
    """A run's series as columns, downsampled (keeping first, last and extreme points)."""
    store.get_run(run_id)
    series = store.read_series([run_id], split_list(keys), x, after_step, max_points)[run_id]
    return OrjsonResponse({"run_id": run_id, "series": series})


@router.get("/metrics", response_model=MultiRunSeriesPublic)
def read_metrics(
    store: StoreDep,
    run_ids: Annotated[list[str], Query(description="run ids, comma-separated or repeated")],
    keys: KeysQuery = None,
    x: XQuery = "step",
    after_step: AfterStepQuery = None,
    max_points: MaxPointsQuery = 1000,
) -> Any:
    """Series of several runs at once (for overlaid charts)."""
    ids = parse_run_ids(run_ids)
    known, _ = store.list_runs(run_ids=ids, limit=len(ids), order_by="id")
    missing = sorted(set(ids) - {r.id for r in known})
    if missing:
        raise NotFound(f"runs not found: {', '.join(map(str, missing))}")
    return OrjsonResponse(
        {"runs": store.read_series(ids, split_list(keys), x, after_step, max_points)}
    )


def parse_run_ids(values: list[str]) -> list[int]:
    """Comma-separated run ids → ints, or a 422 naming the bad one."""
    ids = parse_ids(split_list(values) or [], "run_ids")
    if not ids:
        raise RequestValidationError(field_error(["query", "run_ids"], "give at least one run id"))
    return list(dict.fromkeys(ids))


@router.get("/runs/{run_id}/metrics/summary")
def metric_summary(run_id: IdPath, store: StoreDep) -> dict[str, MetricSummary]:
    """Latest, min, max and count of every key of a run."""
    store.get_run(run_id)
    return store.metric_summary(run_id)


@router.get("/runs/{run_id}/metric-keys")
def metric_keys(run_id: IdPath, store: StoreDep) -> MetricKeysPublic:
    """The metric keys a run has logged, sorted."""
    store.get_run(run_id)
    return MetricKeysPublic(data=store.metric_keys(run_id))
