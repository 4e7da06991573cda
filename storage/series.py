"""Metric points in and out: validating batches, packing chunks, and the JSON coding of values.

JSON has no NaN or infinity, so the API carries non-finite values as the strings "nan", "inf" and
"-inf" (charts draw them as gaps); inside the store they are exact float64 values.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from storage.errors import BatchTooLarge, InvalidBatch
from storage.limits import max_length, text_problem

# One request or write_batch call carries at most this many points (HTTP 413 past it).
MAX_BATCH_POINTS = 100_000
MAX_KEY_LENGTH = max_length("metrics.key")
MAX_STEP = 2**63 - 1  # steps are int64

_TEXT_VALUES = {
    "nan": math.nan,
    "NaN": math.nan,
    "inf": math.inf,
    "Infinity": math.inf,
    "+inf": math.inf,
    "-inf": -math.inf,
    "-Infinity": -math.inf,
}


@dataclass
class Series:
    """Columns of one key: int64 steps, float64 values and wall times, in step order."""

    steps: np.ndarray
    values: np.ndarray
    wall_times: np.ndarray

    def __len__(self) -> int:
        return len(self.steps)


def _value(v: Any, field: str) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool):
        raise InvalidBatch(f"{field} must be a number, got a boolean", field)
    if isinstance(v, (int, float)):
        try:
            return float(v)
        except OverflowError:
            raise InvalidBatch(f"{field} is out of the float64 range", field) from None
    if isinstance(v, str) and v in _TEXT_VALUES:
        return _TEXT_VALUES[v]
    raise InvalidBatch(
        f"{field} must be a number (or null, 'nan', 'inf', '-inf'), got {v!r}", field
    )


def _wall_time(v: Any, field: str, now: float) -> float:
    """A point's wall time: seconds since the epoch, finite (None: now)."""
    if v is None:
        return now
    t = _value(v, field)
    if not math.isfinite(t):
        raise InvalidBatch(f"{field} must be a finite number of seconds, got {v!r}", field)
    return t


def _step(v: Any, field: str) -> int:
    if (
        isinstance(v, bool)
        or not isinstance(v, (int, float))
        or (isinstance(v, float) and not v.is_integer())
    ):
        raise InvalidBatch(f"{field} must be an integer step, got {v!r}", field)
    if v < 0:
        raise InvalidBatch(f"{field} must be ≥ 0, got {v!r}", field)
    if v > MAX_STEP:
        raise InvalidBatch(f"{field} must be at most {MAX_STEP}, got {v!r}", field)
    return int(v)


def _check_key(key: Any, field: str) -> str:
    if not isinstance(key, str) or not key.strip():
        raise InvalidBatch(f"{field}: a metric key must be a non-empty string", field)
    if len(key) > MAX_KEY_LENGTH:
        raise InvalidBatch(f"{field}: metric key longer than {MAX_KEY_LENGTH} characters", field)
    if text_problem(key, MAX_KEY_LENGTH):
        raise InvalidBatch(f"{field}: metric key {text_problem(key, MAX_KEY_LENGTH)}", field)
    return key


def _list_column(cols: Mapping[str, Any], key: str, name: str) -> list[Any]:
    col = cols.get(name)
    if not isinstance(col, list):
        raise InvalidBatch(f"{key}.{name} must be a list", f"{key}.{name}")
    return col


def _columns(key: str, cols: Any, now: float) -> Series:
    if not isinstance(cols, Mapping):
        raise InvalidBatch(f"{key} must be an object with 'step' and 'value' lists", key)
    steps, values = _list_column(cols, key, "step"), _list_column(cols, key, "value")
    walls = cols.get("wall_time")
    if len(steps) != len(values):
        raise InvalidBatch(f"{key}: 'step' and 'value' differ in length", f"{key}.value")
    if walls is not None and (not isinstance(walls, list) or len(walls) != len(steps)):
        raise InvalidBatch(f"{key}.wall_time must be a list as long as 'step'", f"{key}.wall_time")
    fast = _fast_columns(steps, values, walls, now)
    if fast is not None:
        return fast
    s = [_step(v, f"{key}.step[{i}]") for i, v in enumerate(steps)]
    x = [_value(v, f"{key}.value[{i}]") for i, v in enumerate(values)]
    w = [_wall_time(v, f"{key}.wall_time[{i}]", now) for i, v in enumerate(walls or [])]
    return Series(
        np.asarray(s, dtype=np.int64),
        np.asarray(x, dtype=np.float64),
        np.asarray(w, dtype=np.float64) if walls is not None else np.full(len(s), now),
    )


_NUMBER = (int, float)


def _plain(col: list, types: tuple[type, ...]) -> bool:
    # Exact type checks: bool is an int subclass, and numpy would also parse numeric strings.
    return all(type(v) in types for v in col)


def _fast_columns(steps: list, values: list, walls: list | None, now: float) -> Series | None:
    """The common case, all plain numbers, converted by numpy in one go (None: take the slow path)."""
    if not (_plain(steps, (int,)) and _plain(values, _NUMBER)):
        return None
    if walls is not None and not _plain(walls, _NUMBER):
        return None
    try:  # a number past int64/float64 range: the slow path names it
        s = np.asarray(steps, dtype=np.int64) if steps else np.zeros(0, np.int64)
        x = np.asarray(values, dtype=np.float64)
    except OverflowError:
        return None
    if len(s) and s.min() < 0:
        return None
    w = np.asarray(walls, dtype=np.float64) if walls is not None else np.full(len(s), now)
    if not np.isfinite(w).all():
        return None  # the slow path names the non-finite wall time
    return Series(s, x, w)


def parse_points(points: Any, now: float | None = None) -> dict[str, Series]:
    """A columnar mapping `{key: {step, value, wall_time}}` or a row list → validated Series per key.

    Raises InvalidBatch naming the field; nothing is partially accepted.
    """
    now = time.time() if now is None else now
    out: dict[str, Series] = {}
    if isinstance(points, Mapping):
        for key, cols in points.items():
            out[_check_key(key, str(key))] = _columns(key, cols, now)
    elif isinstance(points, Sequence) and not isinstance(points, (str, bytes)):
        rows: dict[str, tuple[list, list, list]] = {}
        for i, row in enumerate(points):
            if not isinstance(row, Mapping):
                raise InvalidBatch(f"[{i}] must be an object with key, step, value", f"[{i}]")
            key = _check_key(row.get("key"), f"[{i}].key")
            cols = rows.setdefault(key, ([], [], []))
            cols[0].append(_step(row.get("step"), f"[{i}].step"))
            cols[1].append(_value(row.get("value"), f"[{i}].value"))
            cols[2].append(_wall_time(row.get("wall_time"), f"[{i}].wall_time", now))
        for key, (s, x, w) in rows.items():
            out[key] = Series(np.asarray(s, np.int64), np.asarray(x, np.float64), np.asarray(w))
    else:
        raise InvalidBatch("a batch is an object of columns per key or a list of rows", "body")
    total = sum(len(s) for s in out.values())
    if total > MAX_BATCH_POINTS:
        raise BatchTooLarge(
            f"batch has {total} points; the limit is {MAX_BATCH_POINTS} points per batch", "body"
        )
    return {k: s for k, s in out.items() if len(s)}


def pack(a: np.ndarray, dtype: str) -> bytes:
    return np.ascontiguousarray(a, dtype=dtype).tobytes()


def unpack(b: bytes, dtype: str) -> np.ndarray:
    return np.frombuffer(b, dtype=dtype)


def encode_values(values: np.ndarray) -> list:
    """float64 array → JSON-able list, non-finite values as 'nan' / 'inf' / '-inf'."""
    out = values.tolist()
    if not np.isfinite(values).all():
        for i in np.flatnonzero(~np.isfinite(values)):
            v = values[i]
            out[i] = "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return out


def value_text(v: float) -> str | None:
    if math.isfinite(v):
        return None
    return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
