"""Decoded series kept in memory between reads and extended by the chunks written since.

Metric chunks are appended and their ids only grow (AUTOINCREMENT on SQLite, ordered commits
on PostgreSQL), so a cached series plus "chunks with a larger id" is exactly the stored series —
unless a resumed trainer rewound the run (storage.metrics.rewind): each entry keeps the key's
stored point count it was read at, and a reader that finds the count moved by anything but the
new chunks reads the series again.
A chart that refreshes a 10^6-point series then costs one small indexed query and the
downsampling, instead of decoding every chunk again.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from storage.series import Series

RunKey = tuple[int, str]


@dataclass(frozen=True)
class Cached:
    last_id: int  # largest chunk id folded into `series`
    series: Series
    count: int  # the key's stored point count (latest_metrics.count) when `series` was read


class SeriesCache:
    def __init__(self, max_points: int = 20_000_000):
        self.max_points = max_points  # ~24 bytes a point: 20M points ≈ 480 MB at most
        self._entries: OrderedDict[RunKey, Cached] = OrderedDict()
        self._points = 0
        self._lock = threading.Lock()

    def get(self, rk: RunKey) -> Cached | None:
        with self._lock:
            entry = self._entries.get(rk)
            if entry is not None:
                self._entries.move_to_end(rk)
            return entry

    def put(self, rk: RunKey, entry: Cached) -> None:
        n = len(entry.series)
        if n > self.max_points:
            return
        with self._lock:
            old = self._entries.pop(rk, None)
            if old is not None:
                self._points -= len(old.series)
            if old is not None and old.last_id > entry.last_id:  # a concurrent reader got further
                entry = old
                n = len(old.series)
            self._entries[rk] = entry
            self._points += n
            while self._points > self.max_points and self._entries:
                _, evicted = self._entries.popitem(last=False)
                self._points -= len(evicted.series)

    def drop(self, rk: RunKey) -> None:
        with self._lock:
            old = self._entries.pop(rk, None)
            if old is not None:
                self._points -= len(old.series)

    def drop_run(self, run_id: int) -> None:
        with self._lock:
            for rk in [rk for rk in self._entries if rk[0] == run_id]:
                self._points -= len(self._entries.pop(rk).series)


def extend(
    series: Series | None, chunks: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
) -> Series:
    """`series` with `chunks` (in id order) appended, kept in step order (stable for ties)."""
    parts = ([series] if series is not None and len(series) else []) + [Series(*c) for c in chunks]
    if not parts:
        return Series(np.zeros(0, np.int64), np.zeros(0), np.zeros(0))
    if len(parts) == 1:
        s = parts[0]
        steps, values, walls = s.steps, s.values, s.wall_times
    else:
        steps = np.concatenate([p.steps for p in parts])
        values = np.concatenate([p.values for p in parts])
        walls = np.concatenate([p.wall_times for p in parts])
    if len(steps) > 1 and not (steps[1:] >= steps[:-1]).all():
        order = np.argsort(steps, kind="stable")
        steps, values, walls = steps[order], values[order], walls[order]
    return Series(steps, values, walls)
