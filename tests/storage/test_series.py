"""read_series: server-side downsampling that keeps what a chart must show, x axes, after_step,
several runs at once."""

from __future__ import annotations

import math

import numpy as np
import pytest

from storage import MAX_BATCH_POINTS, InvalidBatch, Store

N = 100_000


def _write_columns(store: Store, run: int, key: str, steps, values, walls=None) -> None:
    """Write long arrays in batches under the per-batch limit, as a client would."""
    steps, values = list(map(int, steps)), list(map(float, values))
    walls = None if walls is None else list(map(float, walls))
    for a in range(0, len(steps), MAX_BATCH_POINTS // 2):
        b = a + MAX_BATCH_POINTS // 2
        cols = {"step": steps[a:b], "value": values[a:b]}
        if walls is not None:
            cols["wall_time"] = walls[a:b]
        store.write_batch(run, {key: cols})


@pytest.fixture
def spiky(store: Store, make_run) -> tuple[int, np.ndarray, np.ndarray]:
    """A 100k-point noisy series with a few one-point spikes, one of them the global min."""
    run = make_run()
    rng = np.random.default_rng(0)
    steps = np.arange(N) * 10
    values = np.sin(np.arange(N) / 3000.0) + rng.normal(0, 0.05, N)
    values[12_345] = 40.0  # global max, a single point
    values[77_777] = -25.0  # global min
    values[50_000] = 10.0
    _write_columns(store, run, "train/loss", steps, values)
    return run, steps, values


def test_downsampling_keeps_first_last_and_extremes(store: Store, spiky) -> None:
    run, steps, values = spiky
    s = store.read_series([run], ["train/loss"], max_points=1000)[run]["train/loss"]
    assert s["downsampled"] is True and s["count"] == N
    assert 100 < len(s["step"]) <= 1000
    assert len(s["step"]) == len(s["value"]) == len(s["wall_time"])
    assert s["step"][0] == 0 and s["step"][-1] == steps[-1]
    assert s["step"] == sorted(s["step"])
    assert max(s["value"]) == 40.0 and min(s["value"]) == -25.0
    assert 10.0 in s["value"]
    # every returned point is a real point of the series
    idx = np.asarray(s["step"]) // 10
    assert np.array_equal(values[idx], np.asarray(s["value"]))


@pytest.mark.parametrize("max_points", [4, 10, 333, 5000])
def test_max_points_is_respected(store: Store, spiky, max_points: int) -> None:
    run, _, _ = spiky
    s = store.read_series(run, ["train/loss"], max_points=max_points)[run]["train/loss"]
    assert len(s["step"]) <= max_points
    assert max(s["value"]) == 40.0 and min(s["value"]) == -25.0


def test_short_series_is_not_downsampled(store: Store, make_run) -> None:
    run = make_run()
    store.write_batch(run, {"k": {"step": list(range(50)), "value": [float(i) for i in range(50)]}})
    s = store.read_series([run], max_points=50)[run]["k"]
    assert s["downsampled"] is False and s["step"] == list(range(50))
    with pytest.raises(InvalidBatch) as e:
        store.read_series([run], max_points=3)
    assert e.value.field == "max_points"
    with pytest.raises(InvalidBatch) as e:
        store.read_series([run], x="epoch")
    assert e.value.field == "x"


def test_nan_does_not_hide_a_spike(store: Store, make_run) -> None:
    """A NaN (a diverged loss, drawn as a gap) next to a spike must not push the spike out."""
    run = make_run()
    values = np.sin(np.arange(N) / 1000.0)
    values[500] = 50.0
    values[501] = math.nan
    _write_columns(store, run, "critic/q", np.arange(N), values)
    s = store.read_series([run], max_points=1000)[run]["critic/q"]
    finite = [v for v in s["value"] if not isinstance(v, str)]
    assert max(finite) == 50.0


def test_after_step(store: Store, make_run) -> None:
    run = make_run()
    store.write_batch(run, {"k": {"step": [1, 2, 3], "value": [1.0, 2.0, 3.0]}})
    store.write_batch(run, {"k": {"step": [4, 5, 6], "value": [4.0, 5.0, 6.0]}})
    assert store.read_series([run], after_step=2)[run]["k"]["step"] == [3, 4, 5, 6]
    assert store.read_series([run], after_step=3)[run]["k"]["step"] == [4, 5, 6]
    assert store.read_series([run], after_step=0)[run]["k"]["step"] == [1, 2, 3, 4, 5, 6]
    assert store.read_series([run], after_step=6)[run] == {}
    # with downsampling: only the tail is considered, and its first/last points survive
    _write_columns(store, run, "big", np.arange(N), np.arange(N) % 97)
    s = store.read_series([run], ["big"], after_step=90_000, max_points=100)[run]["big"]
    assert s["step"][0] == 90_001 and s["step"][-1] == N - 1 and len(s["step"]) <= 100


def test_x_wall_time_downsamples_on_time(store: Store, make_run) -> None:
    run = make_run()
    n = 20_000
    steps = np.arange(n)
    # the clock is not monotone in steps (two actors); a spike sits at the latest time
    walls = 1_000.0 + (steps % 2) * 5_000 + steps * 0.01
    values = np.cos(steps / 100.0)
    values[n - 1] = 9.0
    _write_columns(store, run, "env/speed", steps, values, walls)
    s = store.read_series([run], x="wall_time", max_points=200)[run]["env/speed"]
    assert s["downsampled"] is True and len(s["wall_time"]) <= 200
    assert s["wall_time"] == sorted(s["wall_time"])
    assert s["wall_time"][0] == walls.min() and s["wall_time"][-1] == walls.max()
    assert max(s["value"]) == 9.0
    by_step = store.read_series([run], x="step", max_points=200)[run]["env/speed"]
    assert by_step["step"] == sorted(by_step["step"])


def test_several_runs_and_key_selection(store: Store, make_run) -> None:
    a, b, c = make_run(), make_run(), make_run()
    store.write_batch(
        a,
        {"eval/reward": {"step": [1, 2], "value": [0.1, 0.2]}, "x": {"step": [1], "value": [0.0]}},
    )
    store.write_batch(b, {"eval/reward": {"step": [1], "value": [0.9]}})
    out = store.read_series([a, b, c], ["eval/reward"])
    assert set(out) == {a, b, c}
    assert out[a]["eval/reward"]["value"] == [0.1, 0.2] and "x" not in out[a]
    assert out[b]["eval/reward"]["value"] == [0.9]
    assert out[c] == {}
    assert set(store.read_series([a])[a]) == {"eval/reward", "x"}


def test_keys_with_sql_special_characters(store: Store, make_run) -> None:
    run = make_run()
    keys = ["eval/success_%", "it's", 'q"uote', "back\\slash", "percent%s"]
    store.write_batch(run, {k: {"step": [1], "value": [float(i)]} for i, k in enumerate(keys)})
    out = store.read_series([run], keys)[run]
    assert {k: v["value"] for k, v in out.items()} == {k: [float(i)] for i, k in enumerate(keys)}
    assert store.metric_keys(run) == sorted(keys)


def test_many_small_batches_read_in_order(store: Store, make_run) -> None:
    """A tracker flushing every second writes many chunks; they read back as one series."""
    run = make_run()
    for i in range(200):
        store.write_batch(run, {"k": {"step": [2 * i, 2 * i + 1], "value": [i, -i]}})
    s = store.read_series([run], max_points=None)[run]["k"]
    assert s["step"] == list(range(400)) and s["count"] == 400
