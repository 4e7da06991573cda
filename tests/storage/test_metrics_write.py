"""write_batch: both input shapes, exact non-finite values, all-or-nothing rejection, batch ids,
and the latest_metrics summary row."""

from __future__ import annotations

import math

import pytest

from storage import MAX_BATCH_POINTS, BatchTooLarge, InvalidBatch, NotFound, Store


def _full(store: Store, run: int, key: str) -> dict:
    return store.read_series([run], [key], max_points=None)[run][key]


def test_columnar_batch_round_trips(store: Store, make_run) -> None:
    run = make_run()
    n = store.write_batch(
        run,
        {
            "eval/reward": {
                "step": [0, 10, 20],
                "value": [0.1, 0.5, 0.9],
                "wall_time": [1.0, 2.0, 3.0],
            },
            "train/loss": {"step": [5, 6], "value": [2, 1]},  # ints are values too
        },
    )
    assert n == 5
    s = _full(store, run, "eval/reward")
    assert (s["step"], s["value"], s["wall_time"]) == (
        [0, 10, 20],
        [0.1, 0.5, 0.9],
        [1.0, 2.0, 3.0],
    )
    assert s["count"] == 3 and s["downsampled"] is False
    loss = _full(store, run, "train/loss")
    assert loss["value"] == [2.0, 1.0]
    assert all(isinstance(t, float) and t > 1e9 for t in loss["wall_time"])  # filled with "now"
    assert store.metric_keys(run) == ["eval/reward", "train/loss"]


def test_row_batch_round_trips(store: Store, make_run) -> None:
    run = make_run()
    rows = [
        {"key": "a", "step": 1, "value": 1.5, "wall_time": 100.0},
        {"key": "b", "step": 1, "value": -2.0, "wall_time": 100.0},
        {"key": "a", "step": 2, "value": 2.5, "wall_time": 101.0},
    ]
    assert store.write_batch(run, rows) == 3
    a = _full(store, run, "a")
    assert (a["step"], a["value"], a["wall_time"]) == ([1, 2], [1.5, 2.5], [100.0, 101.0])
    assert _full(store, run, "b")["value"] == [-2.0]


def test_nan_and_infinities_round_trip(store: Store, make_run) -> None:
    run = make_run()
    # floats from Python callers and the API's strings both work
    store.write_batch(
        run, {"q": {"step": [1, 2, 3, 4], "value": [math.nan, math.inf, -math.inf, 1.0]}}
    )
    store.write_batch(run, {"q": {"step": [5, 6, 7], "value": ["nan", "inf", "-inf"]}})
    store.write_batch(run, [{"key": "r", "step": 1, "value": "-inf"}])
    assert _full(store, run, "q")["value"] == ["nan", "inf", "-inf", 1.0, "nan", "inf", "-inf"]
    assert _full(store, run, "r")["value"] == ["-inf"]
    summ = store.metric_summary(run)
    assert summ["q"]["latest"] == "-inf" and summ["q"]["step"] == 7
    assert summ["q"]["min"] == 1.0 and summ["q"]["max"] == 1.0  # over finite values
    assert summ["r"]["latest"] == "-inf" and summ["r"]["min"] is None


def _nothing_written(store: Store, run: int) -> None:
    assert store.read_series([run])[run] == {}
    assert store.metric_summary(run) == {}


@pytest.mark.parametrize(
    ("points", "field"),
    [
        (
            {
                "good": {"step": [1, 2], "value": [1.0, 2.0]},
                "bad": {"step": [1, 2, 3], "value": [1.0, "x", 3.0]},
            },
            "bad.value[1]",
        ),
        ({"k": {"step": [1, 2, 3], "value": [1.0, 2.0]}}, "k.value"),
        ({"k": {"step": [1, 2], "value": [1.0, 2.0], "wall_time": [1.0]}}, "k.wall_time"),
        ({"k": {"step": [1, -5, 3], "value": [1.0, 2.0, 3.0]}}, "k.step[1]"),
        ({"k": {"step": [1, 2.5], "value": [1.0, 2.0]}}, "k.step[1]"),
        ({"k": {"step": [1, True], "value": [1.0, 2.0]}}, "k.step[1]"),
        ({"k": {"step": [1, 2], "value": [1.0, False]}}, "k.value[1]"),
        ({"k": {"step": [1], "value": [1.0], "wall_time": ["noon"]}}, "k.wall_time[0]"),
        ({"k": {"value": [1.0]}}, "k.step"),
        ({"k": [1, 2, 3]}, "k"),
        ({"": {"step": [1], "value": [1.0]}}, ""),
        ({"x" * 251: {"step": [1], "value": [1.0]}}, "x" * 251),
        (
            [{"key": "a", "step": 1, "value": 1.0}, {"key": "a", "step": -1, "value": 2.0}],
            "[1].step",
        ),
        (
            [{"key": "a", "step": 1, "value": 1.0}, {"key": "a", "step": 2, "value": "hi"}],
            "[1].value",
        ),
        ([{"key": "a", "step": 1, "value": 1.0}, {"step": 2, "value": 1.0}], "[1].key"),
        ([{"key": "a", "step": 1, "value": 1.0}, 7], "[1]"),
        ("not a batch", "body"),
    ],
)
def test_rejected_batch_writes_nothing_and_names_field(
    store: Store, make_run, points, field: str
) -> None:
    run = make_run()
    with pytest.raises(InvalidBatch) as e:
        store.write_batch(run, points)
    assert e.value.field == field
    _nothing_written(store, run)


@pytest.mark.parametrize(
    ("points", "field"),
    [
        ({"k": {"step": [1, 2**63], "value": [1.0, 2.0]}}, "k.step[1]"),
        ({"k": {"step": [1, 1e300], "value": [1.0, 2.0]}}, "k.step[1]"),
        ([{"key": "k", "step": 2**64, "value": 1.0}], "[0].step"),
        ({"k": {"step": [1, 2], "value": [1.0, 10**400]}}, "k.value[1]"),
    ],
)
def test_out_of_range_numbers_are_rejected_not_crashing(
    store: Store, make_run, points, field: str
) -> None:
    """A step past int64 (orjson parses up to 2**64) or a value past float64 is bad input: it must
    be an InvalidBatch naming the field (HTTP 422), not an OverflowError (HTTP 500)."""
    run = make_run()
    with pytest.raises(InvalidBatch) as e:
        store.write_batch(run, points)
    assert e.value.field == field
    _nothing_written(store, run)


def test_batch_over_the_limit_is_refused(store: Store, make_run) -> None:
    run = make_run()
    n = MAX_BATCH_POINTS // 2 + 1
    big = {k: {"step": list(range(n)), "value": [0.0] * n} for k in ("a", "b")}
    with pytest.raises(BatchTooLarge) as e:
        store.write_batch(run, big)
    assert str(MAX_BATCH_POINTS) in str(e.value)
    _nothing_written(store, run)
    # exactly at the limit is fine
    ok = {"a": {"step": list(range(MAX_BATCH_POINTS)), "value": [1.0] * MAX_BATCH_POINTS}}
    assert store.write_batch(run, ok) == MAX_BATCH_POINTS


def test_unknown_run_writes_nothing(store: Store) -> None:
    with pytest.raises(NotFound):
        store.write_batch(4242, {"k": {"step": [1], "value": [1.0]}}, batch_id="b1")
    # the batch id was not consumed either: once the run exists the same batch is stored
    run = store.create_run().id
    assert store.write_batch(run, {"k": {"step": [1], "value": [1.0]}}, batch_id="b1") == 1


def test_repeated_batch_id_is_stored_once(store: Store, make_run) -> None:
    run, other = make_run(), make_run()
    batch = {"k": {"step": [1, 2, 3], "value": [1.0, 2.0, 3.0]}}
    assert store.write_batch(run, batch, batch_id="3f2a") == 3
    assert store.write_batch(run, batch, batch_id="3f2a") == 0  # a client's retry
    assert store.write_batch(run, batch, batch_id="another") == 3
    assert _full(store, run, "k")["count"] == 6
    assert store.metric_summary(run)["k"]["count"] == 6
    # batch ids are per run
    assert store.write_batch(other, batch, batch_id="3f2a") == 3
    with pytest.raises(InvalidBatch) as e:
        store.write_batch(run, batch, batch_id="x" * 65)
    assert e.value.field == "batch_id"


def test_latest_min_max_count_with_out_of_order_steps(store: Store, make_run) -> None:
    run = make_run()
    store.write_batch(run, {"r": {"step": [10, 20, 30], "value": [5.0, -1.0, 2.0]}})
    # a late batch with older steps (a resumed actor) must not become "latest"
    store.write_batch(run, {"r": {"step": [3, 4], "value": [100.0, -50.0]}})
    s = store.metric_summary(run)["r"]
    assert (s["latest"], s["step"], s["min"], s["max"], s["count"]) == (2.0, 30, -50.0, 100.0, 5)
    # within a batch: the highest step wins, not the last position
    store.write_batch(run, {"r": {"step": [40, 35], "value": [7.0, 8.0]}})
    s = store.metric_summary(run)["r"]
    assert (s["latest"], s["step"], s["count"]) == (7.0, 40, 7)
    # a repeated step later on replaces the latest value (last written wins)
    store.write_batch(run, {"r": {"step": [40], "value": [9.0]}})
    assert store.metric_summary(run)["r"]["latest"] == 9.0
    # the full series is in step order
    assert _full(store, run, "r")["step"] == [3, 4, 10, 20, 30, 35, 40, 40]


def test_summary_of_several_runs(store: Store, make_run) -> None:
    a, b, empty = make_run(), make_run(), make_run()
    store.write_batch(a, {"x": {"step": [1], "value": [1.0]}, "y": {"step": [2], "value": [2.0]}})
    store.write_batch(b, {"x": {"step": [1, 2], "value": [3.0, 4.0]}})
    out = store.metric_summary([a, b, empty])
    assert set(out[a]) == {"x", "y"} and out[b]["x"]["latest"] == 4.0 and out[empty] == {}
    assert out[b]["x"]["count"] == 2 and out[b]["x"]["min"] == 3.0
