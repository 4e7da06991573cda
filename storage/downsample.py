"""Server-side downsampling of a series to what a chart can show.

Min/max buckets: the x range is cut into equal-width buckets and each bucket keeps its first, last,
lowest and highest point, in x order. Spikes and the series' ends survive, which plain striding
(TensorBoard, Aim) loses; it is also a few vectorised numpy passes, fast on 10^6 points.
"""

from __future__ import annotations

import numpy as np

_VECTORISED_MAX_POINTS = 200_000
"""Up to this length the per-bucket extremes come from segment reductions (a few passes over the
series); longer series loop over the buckets. A Python loop over 250 buckets cost ~1 ms a series,
which dominated a first page load of Compare's 200 series of ~10^4 points."""


def _segment_ids(starts: np.ndarray, n: int) -> np.ndarray:
    """The segment of each of n positions, segments starting at `starts` (starts[0] == 0): a
    cumulative sum of segment starts, several times faster than np.repeat with counts."""
    marks = np.zeros(n, dtype=np.int32)
    marks[starts[1:]] = 1
    return np.cumsum(marks)


def _segment_arg(y: np.ndarray, starts: np.ndarray, segment: np.ndarray, reduce: np.ufunc):
    """Index of the first extreme (``reduce`` = np.minimum or np.maximum) of each segment of y
    (`segment`: each position's segment, from _segment_ids), vectorised: the segment's extreme,
    then its first position. Every segment has a hit: NaN arrives already replaced by ±inf."""
    extreme = reduce.reduceat(y, starts)
    hits = np.flatnonzero(y == extreme[segment])
    first = np.flatnonzero(np.diff(segment[hits], prepend=-1))  # sorted: where it changes
    return hits[first]


def _sorted_unique(a: np.ndarray) -> np.ndarray:
    """np.unique for small int arrays without its hashing and bookkeeping (sort, drop repeats)."""
    a = np.sort(a)
    return a[np.diff(a, prepend=a[:1] - 1) != 0] if len(a) else a


def _bucket_starts(x: np.ndarray, max_points: int) -> np.ndarray:
    """First index of each non-empty equal-width x bucket (max_points // 4 buckets)."""
    n = len(x)
    n_buckets = max(1, max_points // 4)
    x0, x1 = float(x[0]), float(x[-1])
    if x1 > x0:
        edges = np.linspace(x0, x1, n_buckets + 1)[1:-1]
        starts = np.concatenate(([0], np.searchsorted(x, edges, side="left")))
    else:
        starts = np.linspace(0, n, n_buckets, endpoint=False).astype(np.int64)
    starts = _sorted_unique(starts)
    return starts[starts < n]


def _nan_free(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """y for the minima and for the maxima: NaN wins neither (±inf still may, a real extreme)."""
    if np.isnan(y).any():
        return np.where(np.isnan(y), np.inf, y), np.where(np.isnan(y), -np.inf, y)
    return y, y


def _thin(keep: np.ndarray, max_points: int) -> np.ndarray:
    """Ties and 4 distinct points per bucket can overshoot slightly: thin evenly."""
    if len(keep) > max_points:
        pick = np.linspace(0, len(keep) - 1, max_points).astype(np.int64)
        keep = keep[np.unique(pick)]
    return keep


def _by_bucket_loop(x: np.ndarray, y: np.ndarray, max_points: int) -> np.ndarray:
    """A long series: a loop over ≤ max_points/4 buckets with numpy's argmin/argmax on each
    slice beats the segment reductions on 10^6 points (no million-element temporaries)."""
    starts = _bucket_starts(x, max_points)
    ends = np.append(starts[1:], len(x)) - 1
    y_lo, y_hi = _nan_free(y)
    keep = np.empty(4 * len(starts), dtype=np.int64)
    for i, (a, b) in enumerate(zip(starts.tolist(), ends.tolist(), strict=True)):
        lo, hi = int(y_lo[a : b + 1].argmin()), int(y_hi[a : b + 1].argmax())
        keep[4 * i : 4 * i + 4] = (a, b, a + lo, a + hi)
    return _thin(_sorted_unique(keep), max_points)


def minmax_indices_many(
    series: list[tuple[np.ndarray, np.ndarray]], max_points: int
) -> list[np.ndarray]:
    """`minmax_indices` of every (x, y) in `series`, computed together.

    Medium series are concatenated and their buckets reduced in one set of segment reductions:
    Compare asks for 200 series of ~10^4 points, where a few dozen numpy calls per series cost
    more than the arithmetic (0.55 ms a series; the first page load waited on it).
    """
    out: list[np.ndarray | None] = [None] * len(series)
    batch: list[tuple[int, np.ndarray, np.ndarray]] = []  # (index, y, bucket starts)
    for i, (x, y) in enumerate(series):
        if len(x) <= max_points:
            out[i] = np.arange(len(x))
        elif len(x) > _VECTORISED_MAX_POINTS:
            out[i] = _by_bucket_loop(x, y, max_points)
        else:
            batch.append((i, y, _bucket_starts(x, max_points)))
    if batch:
        sizes = np.array([len(y) for _, y, _ in batch])
        offsets = np.concatenate(([0], np.cumsum(sizes)[:-1]))
        # One series after the other: each one's buckets are segments of the concatenation, and
        # every series' first bucket starts at its offset, so the segments tile it exactly.
        starts = np.concatenate([st + off for (_, _, st), off in zip(batch, offsets, strict=True)])
        total = int(sizes.sum())
        ends = np.append(starts[1:], total) - 1
        segment = _segment_ids(starts, total)
        y_lo, y_hi = _nan_free(np.concatenate([y for _, y, _ in batch]))
        keep = np.concatenate(
            (
                starts,
                ends,
                _segment_arg(y_lo, starts, segment, np.minimum),
                _segment_arg(y_hi, starts, segment, np.maximum),
            )
        )
        keep = _sorted_unique(keep)  # sorted globally: each series' indices are contiguous
        cuts = np.searchsorted(keep, np.append(offsets, total))
        for j, (i, _, _) in enumerate(batch):
            out[i] = _thin(keep[cuts[j] : cuts[j + 1]] - offsets[j], max_points)
    return out  # type: ignore[return-value]  # every slot is filled above


def minmax_indices(x: np.ndarray, y: np.ndarray, max_points: int) -> np.ndarray:
    """Sorted indices of at most `max_points` points of (x, y) that keep its shape.

    `x` must be sorted. Non-finite y are kept only as bucket ends (first/last), never as extremes.
    """
    return minmax_indices_many([(x, y)], max_points)[0]
