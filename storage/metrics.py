"""The metric store: batch writes in one transaction, columnar downsampled reads, summaries.

`write_batch` is the only write path (a single point is a batch of one), as in MLflow's store.
`rewind` is the one exception to append-only: a trainer resumed from a checkpoint at step S
drops the points its dead predecessor logged after S, because it logs those steps again.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Sequence
from typing import Any, cast

import numpy as np
from sqlalchemy import Connection, Select, Table, case, delete, func, insert, select, text, update
from sqlalchemy.dialects import postgresql, sqlite

from storage import models
from storage.downsample import minmax_indices_many
from storage.errors import InvalidBatch, NotFound
from storage.models import utcnow
from storage.series import Series, encode_values, pack, unpack, value_text
from storage.series_cache import Cached, SeriesCache, extend

# Declarative types __table__ as any FromClause; a mapped class's is the Table it declares, which
# insert/update/delete take.
M = cast(Table, models.MetricChunk.__table__)
L = cast(Table, models.LatestMetric.__table__)
B = cast(Table, models.MetricBatch.__table__)
E = cast(Table, models.Event.__table__)


def _dialect_insert(conn: Connection, table):
    return (postgresql.insert if conn.dialect.name == "postgresql" else sqlite.insert)(table)


def write_batch(
    conn: Connection, run_id: int, batch: dict[str, Series], batch_id: str | None = None
) -> int:
    """Store a parsed batch inside the caller's transaction; returns the number of points written.

    A batch id already stored for this run makes the call a no-op returning 0, so a client may
    retry a batch whose answer it never saw without storing any point twice.
    """
    if conn.execute(select(models.Run.id).where(models.Run.id == run_id)).first() is None:
        raise NotFound(f"run {run_id} not found")
    _serialize_writers(conn)
    total = sum(len(s) for s in batch.values())
    if batch_id is not None:
        if not isinstance(batch_id, str) or not 0 < len(batch_id) <= 64:
            raise InvalidBatch("batch id must be a string of 1 to 64 characters", "batch_id")
        stmt = _dialect_insert(conn, B).values(run_id=run_id, batch_id=batch_id, points=total)
        # RETURNING, not rowcount: psycopg reports -1 for a skipped ON CONFLICT insert
        stmt = stmt.on_conflict_do_nothing().returning(B.c.batch_id)
        if conn.execute(stmt).first() is None:
            return 0
    if not batch:
        return 0
    conn.execute(
        insert(M),
        [
            {
                "run_id": run_id,
                "key": key,
                "count": len(s),
                "step_min": int(s.steps.min()),
                "step_max": int(s.steps.max()),
                "steps": pack(s.steps, "<i8"),
                "values": pack(s.values, "<f8"),
                "wall_times": pack(s.wall_times, "<f8"),
            }
            for key, s in batch.items()
        ],
    )
    _update_latest(conn, run_id, batch)
    return total


def _serialize_writers(conn: Connection) -> None:
    if conn.dialect.name == "postgresql":
        # chunk ids must become visible in id order, or the live cursor skips a slower batch
        conn.execute(text("SELECT pg_advisory_xact_lock(7270001)"))


def _latest_row(run_id: int, key: str, s: Series) -> dict[str, Any]:
    """The latest_metrics row summing up the points `s` (latest step; among ties, last written)."""
    last = int(np.flatnonzero(s.steps == s.steps.max())[-1])
    finite = s.values[np.isfinite(s.values)]
    v = float(s.values[last])
    return {
        "run_id": run_id,
        "key": key,
        "step": int(s.steps[last]),
        "value": v if value_text(v) is None else None,
        "value_text": value_text(v),
        "wall_time": float(s.wall_times[last]),
        "min_value": float(finite.min()) if len(finite) else None,
        "max_value": float(finite.max()) if len(finite) else None,
        "count": len(s),
    }


def _update_latest(conn: Connection, run_id: int, batch: dict[str, Series]) -> None:
    rows = [_latest_row(run_id, key, s) for key, s in batch.items()]
    stmt = _dialect_insert(conn, L)
    ex = stmt.excluded
    newer = ex.step >= L.c.step
    stmt = stmt.on_conflict_do_update(
        index_elements=[L.c.run_id, L.c.key],
        set_={
            "step": case((newer, ex.step), else_=L.c.step),
            "value": case((newer, ex.value), else_=L.c.value),
            "value_text": case((newer, ex.value_text), else_=L.c.value_text),
            "wall_time": case((newer, ex.wall_time), else_=L.c.wall_time),
            "min_value": case(
                (L.c.min_value.is_(None), ex.min_value),
                (ex.min_value < L.c.min_value, ex.min_value),
                else_=L.c.min_value,
            ),
            "max_value": case(
                (L.c.max_value.is_(None), ex.max_value),
                (ex.max_value > L.c.max_value, ex.max_value),
                else_=L.c.max_value,
            ),
            "count": L.c.count + ex.count,
        },
    )
    conn.execute(stmt, rows)


def rewind(conn: Connection, run_id: int, after_step: int) -> tuple[int, list[str]]:
    """Drop the run's points with step > `after_step` (and its `eval` events past it), inside the
    caller's transaction; returns (points dropped, keys touched).

    Chunks that straddle the step are rewritten in place (same id), those wholly after it are
    deleted, and the summary rows of the touched keys are computed again from what is left. A
    cached series of another process notices through latest_metrics.count (see `_load`); live
    subscribers through the `rewind` event recorded here (backend/services/live.py makes it a resync).
    """
    if conn.execute(select(models.Run.id).where(models.Run.id == run_id)).first() is None:
        raise NotFound(f"run {run_id} not found")
    _serialize_writers(conn)
    q = select(M.c.id, M.c.key, M.c.steps, M.c["values"], M.c.wall_times).where(
        M.c.run_id == run_id, M.c.step_max > after_step
    )
    dropped, touched = 0, set()
    for cid, key, *cols in conn.execute(q).all():
        steps, values, walls = (
            unpack(cols[0], "<i8"),
            unpack(cols[1], "<f8"),
            unpack(cols[2], "<f8"),
        )
        keep = steps <= after_step
        dropped += int(len(steps) - keep.sum())
        touched.add(key)
        if not keep.any():
            conn.execute(delete(M).where(M.c.id == cid))
            continue
        conn.execute(
            update(M)
            .where(M.c.id == cid)
            .values(
                count=int(keep.sum()),
                step_max=int(steps[keep].max()),
                steps=pack(steps[keep], "<i8"),
                values=pack(values[keep], "<f8"),
                wall_times=pack(walls[keep], "<f8"),
            )
        )
    if not touched:
        return 0, []
    keys = sorted(touched)
    left = _load(conn, [run_id], keys, None)
    conn.execute(delete(L).where(L.c.run_id == run_id, L.c.key.in_(keys)))
    rows = [_latest_row(run_id, k, left[(run_id, k)]) for k in keys if (run_id, k) in left]
    if rows:
        conn.execute(insert(L), rows)
    conn.execute(delete(E).where(E.c.run_id == run_id, E.c.kind == "eval", E.c.step > after_step))
    payload = {"after_step": after_step, "discarded": dropped, "keys": keys}
    conn.execute(
        insert(E).values(
            run_id=run_id, kind="rewind", step=after_step, payload=payload, created_at=utcnow()
        )
    )
    return dropped, keys


def _fetch(conn: Connection, q: Select) -> list[tuple]:
    # Compiled once, run on the raw DBAPI cursor: SQLAlchemy's per-row blob processing costs more
    # than the query itself when a series is a few hundred 80 kB chunks. No ORDER BY: SQLite would
    # then scan the table in id order instead of using the index; rows are sorted by id here.
    compiled = q.compile(conn, compile_kwargs={"literal_binds": True})
    return sorted(conn.exec_driver_sql(str(compiled)).fetchall())


def _chunk_query(run_ids: Sequence[int], keys: Sequence[str] | None, after_id: int = 0):
    q = select(M.c.id, M.c.run_id, M.c.key, M.c.steps, M.c["values"], M.c.wall_times).where(
        M.c.run_id.in_(list(run_ids))
    )
    if keys:
        q = q.where(M.c.key.in_(list(keys)))
    if after_id:
        q = q.where(M.c.id > after_id)
    return q


def _decode(row: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return unpack(row[3], "<i8"), unpack(row[4], "<f8"), unpack(row[5], "<f8")


def _load(
    conn: Connection,
    run_ids: Sequence[int],
    keys: Sequence[str] | None,
    after_step: int | None,
    cache: SeriesCache | None = None,
) -> dict[tuple[int, str], Series]:
    """Full series per (run, key), from the cache plus the chunks stored since, then cut.

    A cached series is used only while its point count plus the points of the newer chunks is
    the key's stored count: a `rewind` (by any process) makes them differ, and the series is
    read again in full. Both counts come from the same snapshot (one read transaction).
    """
    counts = _counts(conn, run_ids, keys)
    wanted = [(r, k) for r in run_ids for k in keys] if keys else sorted(counts)
    cached = {rk: e for rk in wanted if cache and (e := cache.get(rk)) is not None}
    new_chunks: dict[tuple[int, str], list] = defaultdict(list)
    last_ids: dict[tuple[int, str], int] = {rk: e.last_id for rk, e in cached.items()}
    if cached:  # cached: only what was written after them
        after = min(e.last_id for e in cached.values())
        runs = sorted({r for r, _ in cached})
        for row in _fetch(conn, _chunk_query(runs, sorted({k for _, k in cached}), after)):
            rk = (row[1], row[2])
            if rk in cached and row[0] > last_ids[rk]:
                new_chunks[rk].append(_decode(row))
                last_ids[rk] = row[0]
        for rk, e in list(cached.items()):
            if e.count + sum(len(c[0]) for c in new_chunks.get(rk, [])) != counts.get(rk):
                del cached[rk], last_ids[rk]  # points were dropped since: read it all again
                new_chunks.pop(rk, None)
                if cache is not None:
                    cache.drop(rk)
    fresh = [rk for rk in wanted if rk not in cached]
    if fresh:  # never read before (or stale): every chunk of these keys
        fresh_set = set(fresh)
        fresh_runs = sorted({r for r, _ in fresh})
        fresh_keys = sorted({k for _, k in fresh})
        for row in _fetch(conn, _chunk_query(fresh_runs, fresh_keys)):
            rk = (row[1], row[2])
            if rk in fresh_set:
                new_chunks[rk].append(_decode(row))
                last_ids[rk] = max(last_ids.get(rk, 0), row[0])
    out = {}
    for rk in wanted:
        chunks = new_chunks.get(rk)
        if rk in cached:
            series = extend(cached[rk].series, chunks) if chunks else cached[rk].series
        elif chunks:
            series = extend(None, chunks)
        else:
            continue  # no such series
        if cache is not None and chunks:
            cache.put(rk, Cached(last_ids[rk], series, counts.get(rk, len(series))))
        if after_step is not None:
            first = int(np.searchsorted(series.steps, after_step, side="right"))
            series = Series(series.steps[first:], series.values[first:], series.wall_times[first:])
            if not len(series):
                continue  # nothing new for this key: as if it had no points
        out[rk] = series
    return out


def _counts(
    conn: Connection, run_ids: Sequence[int], keys: Sequence[str] | None
) -> dict[tuple[int, str], int]:
    """Stored points per (run, key) from the summary rows (every key of the runs if no keys)."""
    q = select(L.c.run_id, L.c.key, L.c.count).where(L.c.run_id.in_(list(run_ids)))
    if keys:
        q = q.where(L.c.key.in_(list(keys)))
    return {(r, k): int(n) for r, k, n in conn.execute(q)}


def _along(s: Series, x: str) -> Series:
    """The series in the order of its x axis (wall times can go back, e.g. after a resume)."""
    walls = s.wall_times
    if x == "wall_time" and len(walls) > 1 and not (walls[1:] >= walls[:-1]).all():
        order = np.argsort(walls, kind="stable")
        return Series(s.steps[order], s.values[order], walls[order])
    return s


def many_series_json(series: list[Series], x: str, max_points: int | None) -> list[dict[str, Any]]:
    """Each series as JSON columns, downsampled on `x` to at most `max_points` points; the
    downsampling of all of them is done at once (minmax_indices_many)."""
    ordered = [_along(s, x) for s in series]
    keeps: Sequence[np.ndarray | None]
    if max_points is None:
        keeps = [None] * len(ordered)
    else:
        xs = [s.wall_times if x == "wall_time" else s.steps for s in ordered]
        keeps = minmax_indices_many(
            [(xv, s.values) for xv, s in zip(xs, ordered, strict=True)], max_points
        )
    out = []
    for s, full, keep in zip(ordered, series, keeps, strict=True):
        downsampled = keep is not None and len(keep) < len(s)
        if downsampled:
            s = Series(s.steps[keep], s.values[keep], s.wall_times[keep])
        out.append(
            {
                "step": s.steps.tolist(),
                "value": encode_values(s.values),
                "wall_time": s.wall_times.tolist(),
                "count": len(full),
                "downsampled": downsampled,
            }
        )
    return out


def read_series(
    conn: Connection,
    run_ids: Iterable[int],
    keys: Sequence[str] | None = None,
    x: str = "step",
    after_step: int | None = None,
    max_points: int | None = 1000,
    cache: SeriesCache | None = None,
) -> dict[int, dict[str, dict[str, Any]]]:
    """`{run_id: {key: {"step": [...], "value": [...], "wall_time": [...], "count", "downsampled"}}}`."""
    if x not in ("step", "wall_time"):
        raise InvalidBatch("x must be 'step' or 'wall_time'", "x")
    if max_points is not None and max_points < 4:
        raise InvalidBatch("max_points must be at least 4", "max_points")
    run_ids = list(run_ids)
    out: dict[int, dict[str, dict[str, Any]]] = {r: {} for r in run_ids}
    loaded = sorted(_load(conn, run_ids, keys, after_step, cache).items())
    for ((run_id, key), _), cols in zip(
        loaded, many_series_json([s for _, s in loaded], x, max_points), strict=True
    ):
        out[run_id][key] = cols
    return out


def read_full(
    conn: Connection, run_id: int, keys: Sequence[str] | None = None
) -> dict[str, Series]:
    """Every point of a run's series, for CSV export."""
    return {k: s for (_, k), s in sorted(_load(conn, [run_id], keys, None).items())}


def summary(
    conn: Connection, run_ids: Sequence[int], keys: Sequence[str] | None = None
) -> dict[int, dict[str, dict[str, Any]]]:
    """Per run and key (every key, or only ``keys``): latest value and its step, min, max and
    number of points."""
    out: dict[int, dict[str, dict[str, Any]]] = {r: {} for r in run_ids}
    q = select(L).where(L.c.run_id.in_(list(run_ids))).order_by(L.c.key)
    if keys is not None:
        q = q.where(L.c.key.in_(list(keys)))
    for row in conn.execute(q):
        out[row.run_id][row.key] = {
            "latest": row.value if row.value_text is None else row.value_text,
            "step": row.step,
            "wall_time": row.wall_time,
            "min": row.min_value,
            "max": row.max_value,
            "count": row.count,
        }
    return out


def keys_and_last_steps(
    conn: Connection, run_ids: Sequence[int]
) -> tuple[list[str], dict[int, int]]:
    """Every metric key any of the runs has (sorted) and each run's highest step of any metric
    (runs without metrics left out): one read of the summary rows' keys and steps, no values."""
    keys: set[str] = set()
    last: dict[int, int] = {}
    for run_id, key, step in conn.execute(
        select(L.c.run_id, L.c.key, L.c.step).where(L.c.run_id.in_(list(run_ids)))
    ):
        keys.add(key)
        last[run_id] = max(last.get(run_id, step), step)
    return sorted(keys), last


def keys(conn: Connection, run_id: int) -> list[str]:
    return list(
        conn.execute(select(L.c.key).where(L.c.run_id == run_id).order_by(L.c.key)).scalars()
    )


def new_chunks(
    conn: Connection, cursor: int, run_ids: Sequence[int] | None = None, limit: int = 2000
) -> tuple[dict[int, dict[str, dict[str, Any]]], int]:
    """Points stored since `cursor` (a chunk id), grouped by run and key, and the new cursor."""
    q = select(M.c.id, M.c.run_id, M.c.key, M.c.steps, M.c["values"], M.c.wall_times).where(
        M.c.id > cursor
    )
    if run_ids:
        q = q.where(M.c.run_id.in_(list(run_ids)))
    out: dict[int, dict[str, dict[str, Any]]] = defaultdict(dict)
    for cid, run_id, key, s, v, w in conn.execute(q.order_by(M.c.id).limit(limit)):
        cursor = max(cursor, cid)
        cols = out[run_id].setdefault(key, {"step": [], "value": [], "wall_time": []})
        cols["step"] += unpack(s, "<i8").tolist()
        cols["value"] += encode_values(unpack(v, "<f8"))
        cols["wall_time"] += unpack(w, "<f8").tolist()
    return dict(out), cursor


def max_chunk_id(conn: Connection) -> int:
    return conn.execute(select(func.coalesce(func.max(M.c.id), 0))).scalar_one()
