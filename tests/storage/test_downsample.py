"""Min/max bucket downsampling: both code paths (segment reductions for medium series, a loop
over buckets for long ones) keep exactly what a plain per-bucket computation keeps."""

from __future__ import annotations

import numpy as np
import pytest

from storage import downsample


def reference(x: np.ndarray, y: np.ndarray, max_points: int) -> np.ndarray:
    """First, last, lowest and highest point of each equal-width x bucket, by plain Python."""
    n_buckets = max(1, max_points // 4)
    edges = np.linspace(x[0], x[-1], n_buckets + 1)
    keep: set[int] = set()
    for i in range(n_buckets):
        last = i == n_buckets - 1
        idx = [j for j in range(len(x)) if edges[i] <= x[j] and (x[j] < edges[i + 1] or last)]
        if not idx:
            continue
        finite = [j for j in idx if not np.isnan(y[j])]
        keep |= {idx[0], idx[-1]}
        if finite:
            keep.add(min(finite, key=lambda j: (y[j], j)))
            keep.add(min(finite, key=lambda j: (-y[j], j)))
    return np.array(sorted(keep))


@pytest.mark.parametrize("vectorised", [True, False])
@pytest.mark.parametrize("seed", range(4))
def test_both_paths_keep_each_buckets_ends_and_extremes(monkeypatch, vectorised, seed):
    rng = np.random.default_rng(seed)
    n = 3000
    x = np.sort(rng.integers(0, 50_000, n))  # uneven spacing, repeated steps
    y = np.round(rng.standard_normal(n), 1)  # ties inside buckets: the first one wins
    y[rng.integers(0, n, 40)] = np.nan
    y[5] = np.inf
    monkeypatch.setattr(downsample, "_VECTORISED_MAX_POINTS", n if vectorised else 0)
    got = downsample.minmax_indices(x, y, 400)
    want = reference(x, y, 400)
    assert len(got) <= 400
    if len(want) <= 400:
        np.testing.assert_array_equal(got, want)
    else:  # overshoot is thinned evenly; what is kept is a subset of the reference
        assert set(got) <= set(want)


def test_all_nan_bucket_keeps_its_ends(monkeypatch):
    x = np.arange(100)
    y = np.ones(100)
    y[40:60] = np.nan  # buckets of 4 points inside this run are all NaN
    monkeypatch.setattr(downsample, "_VECTORISED_MAX_POINTS", 10**6)
    got = downsample.minmax_indices(x, y, 80)
    np.testing.assert_array_equal(got, reference(x, y, 80))


def test_many_series_at_once_keep_what_each_keeps_alone(monkeypatch):
    """Compare downsamples 200 series in one call: the concatenated reductions must not let one
    series' buckets leak into the next (short, NaN-laden, constant-x and long ones mixed)."""
    rng = np.random.default_rng(7)
    series = []
    for n in (50, 3000, 1200, 5000, 400, 2500):
        x = np.sort(rng.integers(0, 10 * n, n))
        y = np.round(rng.standard_normal(n), 1)
        y[rng.integers(0, n, n // 50)] = np.nan
        series.append((x, y))
    series.append((np.full(900, 7), rng.standard_normal(900)))  # every point at one step
    monkeypatch.setattr(downsample, "_VECTORISED_MAX_POINTS", 4000)  # the 5000 one loops
    together = downsample.minmax_indices_many(series, 400)
    for (x, y), got in zip(series, together, strict=True):
        np.testing.assert_array_equal(got, downsample.minmax_indices(x, y, 400))
        want = reference(x, y, 400) if len(x) > 400 else np.arange(len(x))
        if len(want) <= 400 and x[-1] > x[0]:
            np.testing.assert_array_equal(got, want)
        assert len(got) <= 400
