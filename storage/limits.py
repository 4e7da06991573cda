"""Bounds of stored values, read from the column definitions in storage.models (one source of truth).

Columns are named as `"table.column"` (`max_length("runs.name")` → 200), so that the API can state
the bounds of what it stores without knowing the ORM models.

PostgreSQL enforces a column's type (VARCHAR(n) lengths, 32-bit INTEGER, no NUL in text) where
SQLite stores anything; the API checks these bounds first, so a value is accepted or refused
identically on both databases and never reaches the database as a 500.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1
MAX_ID = INT64_MAX
"""largest row id (BIGINT on PostgreSQL, SQLite's 64-bit INTEGER)"""
MAX_TEXT_LENGTH = 100_000
"""characters of an unbounded TEXT column (notes, descriptions) the API accepts"""
MAX_JSON_DEPTH = 32
"""nesting levels of a JSON field (config, tags, payload, metadata): deeper documents break
recursive readers (dataclasses.asdict, the JSON encoders) long before they are useful"""
MAX_JSON_BYTES = 1 << 20
"""encoded size of one JSON field"""
MAX_TAGS = 100
MAX_TAG_LENGTH = 200


def _column_type(column: str) -> Any:
    from storage.models import Base  # here, not at the top: models is the heavier import

    table, _, name = column.partition(".")
    try:
        return Base.metadata.tables[table].columns[name].type
    except KeyError:
        raise KeyError(f"no column {column!r} in the schema (give it as table.column)") from None


def max_length(column: str) -> int:
    """The length of a VARCHAR column (`max_length("runs.name")` → 200)."""
    from sqlalchemy import String  # as _column_type: the constants above need no SQLAlchemy

    t = _column_type(column)
    if not isinstance(t, String) or t.length is None:
        return MAX_TEXT_LENGTH
    return t.length


def int_range(column: str) -> tuple[int, int]:
    """(min, max) of an integer column as PostgreSQL stores it (INTEGER is 32-bit there)."""
    from sqlalchemy import BigInteger, Integer

    t = _column_type(column)  # models.PK is BIGINT with a variant: SQLite's INTEGER is 64-bit too
    if isinstance(t, BigInteger):
        return INT64_MIN, INT64_MAX
    if isinstance(t, Integer):
        return INT32_MIN, INT32_MAX
    raise TypeError(f"{column} is not an integer column")


def unstorable(value: str) -> str | None:
    """Why no database stores the text `value` as given (None: every one does)."""
    if "\x00" in value:
        return "must not contain NUL characters"
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        return "must be valid Unicode (a lone surrogate cannot be stored)"
    return None


def text_problem(value: str, limit: int) -> str | None:
    """Why `value` cannot be stored in a text column of `limit` characters (None: it can)."""
    if (problem := unstorable(value)) is not None:
        return problem
    if len(value) > limit:
        return f"at most {limit} characters (got {len(value)})"
    return None


def json_problem(
    value: Any, max_depth: int = MAX_JSON_DEPTH, max_bytes: int = MAX_JSON_BYTES
) -> tuple[list[str | int], str] | None:
    """(where, why) `value` is not a storable JSON value, or None; `where` is the path to the
    offending part (`["a", 3]` for `value["a"][3]`).

    Checked without recursion (an explicit stack), so a document nested 100,000 levels deep is
    refused, not a RecursionError. Strings and keys must be storable text (no NUL: PostgreSQL's
    text cannot hold it); numbers must be finite (JSON has no NaN) and integers 64-bit.
    """
    stack: list[tuple[Any, list[str | int]]] = [(value, [])]
    while stack:
        v, where = stack.pop()
        if len(where) > max_depth:
            return where[:max_depth], f"nested deeper than {max_depth} levels"
        if isinstance(v, Mapping):
            for k, child in v.items():
                if not isinstance(k, str):
                    return where, "object keys must be strings"
                if (problem := unstorable(k)) is not None:
                    return where, f"key {problem}"
                stack.append((child, [*where, k]))
        elif isinstance(v, (list, tuple)):
            stack.extend((c, [*where, i]) for i, c in enumerate(v))
        elif isinstance(v, str):
            if (problem := unstorable(v)) is not None:
                return where, problem
        elif isinstance(v, float):
            if not math.isfinite(v):
                return where, "must be a finite number"
        elif isinstance(v, int) and not isinstance(v, bool):
            if not INT64_MIN <= v <= INT64_MAX:
                return where, "integer out of the 64-bit range"
        elif v is not None and not isinstance(v, bool):
            return where, f"not a JSON value ({type(v).__name__})"
    size = len(json.dumps(value, separators=(",", ":"), ensure_ascii=False).encode())
    if size > max_bytes:
        return [], f"at most {max_bytes} bytes encoded (got {size})"
    return None
