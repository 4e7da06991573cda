"""Rewinding a run's metrics (a trainer resumed from its checkpoint at step S drops what its dead
predecessor logged after S): series, summary, events and other processes' caches agree."""

from __future__ import annotations

from pathlib import Path

import pytest

from storage import InvalidBatch, NotFound, Store


def _steps(store: Store, run: int) -> dict[str, list[int]]:
    return {k: s["step"] for k, s in store.read_series(run, max_points=None)[run].items()}


def test_rewind_drops_later_points_everywhere_and_the_steps_are_logged_once(
    store: Store, make_run, db_url: str, data_dir: Path
) -> None:
    run = make_run()
    store.write_batch(run, {"a": {"step": [0, 2, 4], "value": [0.0, 2.0, 4.0]}})
    store.write_batch(run, {"a": {"step": [6, 8], "value": [6.0, 80.0]}})  # straddles step 6
    store.write_batch(run, {"late": {"step": [8, 9], "value": [1.0, 1.0]}})  # wholly after it
    store.log_event(run, "eval", {"reward": 1.0}, step=4)
    store.log_event(run, "eval", {"reward": 2.0}, step=8)
    assert _steps(store, run) == {"a": [0, 2, 4, 6, 8], "late": [8, 9]}  # cached by `store`

    trainer = Store(db_url, data_dir)  # the resumed trainer writes the database directly
    try:
        assert trainer.rewind_metrics(run, 6) == 3
        assert trainer.rewind_metrics(run, 6) == 0  # nothing left after step 6
        trainer.write_batch(run, {"a": {"step": [8], "value": [8.0]}})  # step 8, logged again
    finally:
        trainer.close()

    assert _steps(store, run) == {"a": [0, 2, 4, 6, 8]}  # the backend's cache noticed
    assert store.read_series(run, ["a"], max_points=None)[run]["a"]["value"][-1] == 8.0
    summary = store.metric_summary(run)
    assert set(summary) == {"a"}
    assert summary["a"] | {"wall_time": None} == {
        "latest": 8.0, "step": 8, "wall_time": None, "min": 0.0, "max": 8.0, "count": 5,
    }  # fmt: skip
    evals = store.list_events(run, kind="eval")
    assert [e.step for e in evals] == [4]
    (rewound,) = store.list_events(run, kind="rewind")
    assert rewound.step == 6 and rewound.payload == {
        "after_step": 6, "discarded": 3, "keys": ["a", "late"],
    }  # fmt: skip


def test_rewind_to_minus_one_empties_the_run(store: Store, make_run) -> None:
    run = make_run()
    store.write_batch(run, {"a": {"step": [0, 1], "value": [0.0, 1.0]}})
    assert store.rewind_metrics(run, -1) == 2
    assert _steps(store, run) == {} and store.metric_summary(run) == {}


def test_rewind_refuses_bad_input(store: Store, make_run) -> None:
    with pytest.raises(NotFound):
        store.rewind_metrics(10**6, 0)
    run = make_run()
    for bad in (-2, 2**63, 1.5, True):
        with pytest.raises(InvalidBatch):
            store.rewind_metrics(run, bad)
