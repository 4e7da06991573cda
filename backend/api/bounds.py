"""Bounds of request fields, derived from the columns they are stored in (storage.limits).

`Annotated[str, text_bounds("runs.name")]` is a string no longer than the column with no NUL;
`Annotated[int, int_bounds("jobs.priority")]` an integer the column holds on PostgreSQL (32-bit
INTEGER); `Annotated[dict[str, Any], json_bounds()]` a JSON value no deeper and no larger than
storage.limits allows. The bounds appear in the OpenAPI schema (maxLength, minimum, maximum), and a
value outside them is a 422 naming the field on SQLite and PostgreSQL alike.

The functions return pydantic metadata, not types: a type checker reads the field's type from
`Annotated`'s first argument, and a call cannot stand where it expects a type.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Annotated, Any

from annotated_types import GroupedMetadata
from fastapi import Path, Query, Request
from fastapi.exceptions import RequestValidationError
from pydantic import AfterValidator, Field
from pydantic_core import PydanticCustomError

from backend.api.errors import field_error
from storage.limits import (
    MAX_ID,
    MAX_JSON_BYTES,
    MAX_JSON_DEPTH,
    MAX_TAG_LENGTH,
    MAX_TAGS,
    MAX_TEXT_LENGTH,
    int_range,
    json_problem,
    max_length,
    unstorable,
)
from storage.params import flatten

PARAM_KEY_LENGTH = max_length("params.key")
JSON_VALUE_ERROR = "json_value"
"""the error type of a JSON field's bounds; its ctx["where"] is the path inside the field"""


def _no_nul(v: str) -> str:
    if (problem := unstorable(v)) is not None:
        raise ValueError(problem)
    return v


@dataclass(frozen=True)
class _Bounds(GroupedMetadata):
    """Several pieces of pydantic metadata as one `Annotated` argument (pydantic unpacks it)."""

    items: tuple[Any, ...]

    def __iter__(self) -> Iterator[Any]:
        return iter(self.items)


def text_bounds(column: str | None = None, *, min_length: int = 0) -> _Bounds:
    """Fits `column` ("table.column"; None: an unbounded TEXT column's API limit) and has no NUL."""
    limit = max_length(column) if column is not None else MAX_TEXT_LENGTH
    return _Bounds((Field(min_length=min_length, max_length=limit), AfterValidator(_no_nul)))


def int_bounds(column: str, *, ge: int | None = None) -> Any:
    """Held by `column` ("table.column") on every database (`ge` narrows the lower bound).

    Strict: JSON's true/false are not the integers 1/0 (pydantic's lax mode took them).
    """
    lo, hi = int_range(column)
    return Field(ge=lo if ge is None else max(lo, ge), le=hi, strict=True)


def _json_checker(max_depth: int, max_bytes: int) -> Callable[[Any], Any]:
    def check(v: Any) -> Any:
        problem = json_problem(v, max_depth, max_bytes)
        if problem is not None:
            where, why = problem
            # errors.py appends `where` to the error's loc: body.config.gamma, not body.config
            raise PydanticCustomError(JSON_VALUE_ERROR, why, {"where": where})
        return v

    return check


def json_bounds(max_depth: int = MAX_JSON_DEPTH, max_bytes: int = MAX_JSON_BYTES) -> _Bounds:
    """At most `max_depth` levels deep and `max_bytes` encoded."""
    return _Bounds(
        (
            AfterValidator(_json_checker(max_depth, max_bytes)),
            Field(description=f"JSON, at most {max_depth} levels deep and {max_bytes} bytes"),
        )
    )


def _param_keys_fit(v: dict[str, Any]) -> dict[str, Any]:
    for key in flatten(v):
        if len(key) > PARAM_KEY_LENGTH:
            raise ValueError(
                f"{key[:60]}…: flattened keys are at most {PARAM_KEY_LENGTH} characters"
            )
    return v


Config = Annotated[dict[str, Any], json_bounds(), AfterValidator(_param_keys_fit)]
"""A run config or params: bounded JSON whose flattened keys fit the params table"""

Tag = Annotated[str, Field(min_length=1, max_length=MAX_TAG_LENGTH), AfterValidator(_no_nul)]
Tags = Annotated[list[Tag], Field(max_length=MAX_TAGS)]

IdPath = Annotated[int, Path(ge=0, le=MAX_ID, description="a row id")]
"""An id in the URL path: ids are 64-bit, a larger number is a 422, an unknown one a 404"""
IdQuery = Annotated[int | None, Query(ge=0, le=MAX_ID, description="a row id")]
Offset = Annotated[int, Query(ge=0, le=MAX_ID)]


MAX_RUN_IDS_CHARS = 20_000
"""a `run_ids` list's length: a page of 1000 ids of up to 19 digits each, with their commas"""


def parse_ids(items: list[str], name: str) -> list[int]:
    """Run ids given as text (`?run_ids=1,2`) → ints, or a 422 naming the query field."""
    ids = []
    for item in items:
        item = item.strip()
        # the length first: int() refuses a text of over 4300 digits (zeros too) with a
        # ValueError, a 500; an id of more digits than MAX_ID's is none, padded or not
        too_long = len(item) > len(str(MAX_ID))
        if not (item.isascii() and item.isdigit()) or too_long or int(item) > MAX_ID:
            msg = f"{item[:40]!r} is not a run id (an integer from 0 to {MAX_ID})"
            raise RequestValidationError(field_error(["query", name], msg, "int_parsing"))
        ids.append(int(item))
    return ids


def no_nul_in_query(request: Request) -> None:
    """422 for a NUL in any query parameter: PostgreSQL cannot compare text holding one."""
    for key, value in request.query_params.multi_items():
        if "\x00" in key or "\x00" in value:
            name = key.replace("\x00", "\\x00")
            raise RequestValidationError(
                field_error(["query", name], "must not contain NUL characters")
            )
