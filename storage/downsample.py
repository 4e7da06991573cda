"""Server-side downsampling of a series to what a chart can show.

Min/max buckets: the x range is cut into equal-width buckets and each bucket keeps its first, last,
lowest and highest point, in x order. Spikes and the series' ends survive, which plain striding
(TensorBoard, Aim) loses; it is also a few vectorised numpy passes, fast on 10^6 points.
"""

from __future__ import annotations

import numpy as np

_VECTORISED_MAX_POINTS = 200_000
"""Up to this length the per-bucket extremes come from segment reductions (a few passes over the
series); longer series loop over the buckets. Compare asks for 200 series of ~10^4 points, where a
Python loop over 250 buckets per series cost ~1 ms each and dominated the first page load."""


def _segment_arg(
    y: np.ndarray, starts: np.ndarray, lengths: np.ndarray, reduce: np.ufunc
) -> np.ndarray:
    """Index of the first extreme (``reduce`` = np.minimum or np.maximum) of each segment
    y[starts[i]:starts[i] + lengths[i]], vectorised: the segment's extreme, then its first
    position. Every segment has a hit: NaN arrives already replaced by ±inf."""
    extreme = reduce.reduceat(y, starts)
    hits = np.flatnonzero(y == np.repeat(extreme, lengths))
    segment = np.searchsorted(starts, hits, side="right") - 1
    first = np.flatnonzero(np.diff(segment, prepend=-1))  # segment is sorted: where it changes
    return hits[first]


def _sorted_unique(a: np.ndarray) -> np.ndarray:
    """np.unique for small int arrays without its hashing and bookkeeping (sort, drop repeats)."""
    a = np.sort(a)
    return a[np.diff(a, prepend=a[:1] - 1) != 0] if len(a) else a


def minmax_indices(x: np.ndarray, y: np.ndarray, max_points: int) -> np.ndarray:
    """Sorted indices of at most `max_points` points of (x, y) that keep its shape.

    `x` must be sorted. Non-finite y are kept only as bucket ends (first/last), never as extremes.
    """
    n = len(x)
    if n <= max_points:
        return np.arange(n)
    n_buckets = max(1, max_points // 4)
    x0, x1 = float(x[0]), float(x[-1])
    if x1 > x0:
        edges = np.linspace(x0, x1, n_buckets + 1)[1:-1]
        starts = np.concatenate(([0], np.searchsorted(x, edges, side="left")))
    else:
        starts = np.linspace(0, n, n_buckets, endpoint=False).astype(np.int64)
    starts = _sorted_unique(starts)
    starts = starts[starts < n]
    ends = np.append(starts[1:], n) - 1

    y_lo = y_hi = y
    if np.isnan(y).any():  # NaN wins neither a min nor a max; ±inf still may (a real extreme)
        y_lo, y_hi = np.where(np.isnan(y), np.inf, y), np.where(np.isnan(y), -np.inf, y)
    if n <= _VECTORISED_MAX_POINTS:
        lengths = ends - starts + 1
        keep = np.concatenate(
            (
                starts,
                ends,
                _segment_arg(y_lo, starts, lengths, np.minimum),
                _segment_arg(y_hi, starts, lengths, np.maximum),
            )
        )
    else:
        keep = np.empty(4 * len(starts), dtype=np.int64)
        # A loop over ≤ max_points/4 buckets with numpy's argmin/argmax on each slice beats the
        # segment reductions above on 10^6 points: no million-element temporaries.
        for i, (a, b) in enumerate(zip(starts.tolist(), ends.tolist(), strict=True)):
            lo, hi = int(y_lo[a : b + 1].argmin()), int(y_hi[a : b + 1].argmax())
            keep[4 * i : 4 * i + 4] = (a, b, a + lo, a + hi)
    keep = _sorted_unique(keep)
    if len(keep) > max_points:  # ties and 4 distinct points per bucket can overshoot slightly
        pick = np.linspace(0, len(keep) - 1, max_points).astype(np.int64)
        keep = keep[np.unique(pick)]
    return keep
