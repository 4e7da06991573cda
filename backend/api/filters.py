"""The run filters shared by GET /api/runs and GET /api/runs.csv, parsed once as a dependency."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any, Literal

from fastapi import Depends, Query, Request
from fastapi.exceptions import RequestValidationError

from backend.api.bounds import IdQuery, Offset, parse_ids
from backend.api.errors import field_error
from storage import RUN_STATUSES
from storage.errors import InvalidBatch
from storage.run_filter import MAX_FILTER_CHARS, InvalidFilter
from storage.run_filter import check as check_filter
from storage.store import ORDERABLE, order_columns

PARAM_PREFIX = "param."


@dataclass(frozen=True)
class RunFilters:
    status: list[str] | None
    tag: str | None
    task: str | None
    method: str | None
    experiment_id: int | None
    params: dict[str, str]
    search: str | None
    run_ids: list[int] | None
    limit: int
    offset: int
    order_by: str
    filter: str | None
    archived: str

    def store_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for Store.list_runs."""
        return {
            "status": self.status,
            "tag": self.tag,
            "task": self.task,
            "method": self.method,
            "experiment_id": self.experiment_id,
            "params": self.params,
            "search": self.search,
            "run_ids": self.run_ids,
            "limit": self.limit,
            "offset": self.offset,
            "order_by": self.order_by,
            "filter": self.filter,
            "archived": self.archived,
        }


def _invalid(name: str, msg: str) -> RequestValidationError:
    return RequestValidationError(field_error(["query", name], msg))


def run_filters(
    request: Request,
    status: Annotated[
        str | None, Query(description="one status, or several separated by commas")
    ] = None,
    tag: Annotated[str | None, Query(description="runs carrying this tag")] = None,
    task: str | None = None,
    method: str | None = None,
    experiment_id: IdQuery = None,
    q: Annotated[
        str | None, Query(description="text search in name, task, method, notes and params")
    ] = None,
    run_ids: Annotated[
        str | None, Query(description="only these runs: ids separated by commas")
    ] = None,
    limit: Annotated[int, Query(ge=1, le=10_000)] = 1000,
    offset: Offset = 0,
    order_by: Annotated[
        str,
        Query(
            description="'-' in front for descending: "
            + ", ".join(sorted(ORDERABLE))
            + ", metrics.KEY (latest value) or params.KEY"
        ),
    ] = "-created_at",
    filter: Annotated[
        str | None,
        Query(
            max_length=MAX_FILTER_CHARS,
            description="the filter language, e.g. `method = constrained and params.alpha < 0.01 "
            "and metrics.eval/reward > 0.9 and tags.paper` (storage/run_filter.py)",
        ),
    ] = None,
    archived: Annotated[
        Literal["exclude", "include", "only"],
        Query(description="archived runs: left out (the default), shown too, or only them"),
    ] = "exclude",
) -> RunFilters:
    """Query filters; any `param.<name>=<value>` narrows to runs whose param has that value."""
    statuses = [s.strip() for s in status.split(",") if s.strip()] if status else None
    for s in statuses or []:
        if s not in RUN_STATUSES:
            raise _invalid("status", f"unknown status {s!r}; one of {', '.join(RUN_STATUSES)}")
    try:
        order_columns(order_by.lstrip("+-"))
    except InvalidBatch:
        raise _invalid(
            "order_by",
            f"cannot order by {order_by!r}; one of {', '.join(sorted(ORDERABLE))}, "
            "metrics.KEY or params.KEY",
        ) from None
    ids = parse_ids([i for i in run_ids.split(",") if i.strip()], "run_ids") if run_ids else None
    params = {
        k[len(PARAM_PREFIX) :]: v
        for k, v in request.query_params.items()
        if k.startswith(PARAM_PREFIX) and len(k) > len(PARAM_PREFIX)
    }
    if filter is not None and filter.strip():
        try:
            check_filter(filter)  # refused here, with the token's column, before any query
        except InvalidFilter as e:
            raise _invalid("filter", str(e)) from None
    return RunFilters(
        statuses, tag, task, method, experiment_id, params, q or None, ids, limit, offset,
        order_by, filter if filter and filter.strip() else None, archived,
    )  # fmt: skip


RunFiltersDep = Annotated[RunFilters, Depends(run_filters)]
