"""changes_since: what the live stream pushes; every new point and event exactly once."""

from __future__ import annotations

from support.patience import patient

from storage import Store


def _drain(store: Store, cursors: tuple[int, int], run_ids=None):
    """Call changes_since until it returns nothing new; merged points, events and final cursors."""
    points: dict[int, dict[str, list]] = {}
    events = []
    while True:
        got, evs, new = store.changes_since(*cursors, run_ids=run_ids)
        for run, series in got.items():
            for key, cols in series.items():
                points.setdefault(run, {}).setdefault(key, []).extend(
                    zip(cols["step"], cols["value"], strict=True)
                )
        events += evs
        if new == cursors and not got and not evs:
            return points, events, cursors
        cursors = new


def test_new_points_and_events_exactly_once(store: Store, make_run) -> None:
    run = make_run()
    store.write_batch(run, {"old": {"step": [1], "value": [1.0]}})
    cursors = store.current_cursors()
    got, evs, after = store.changes_since(*cursors)
    assert got == {} and evs == [] and after == cursors  # nothing before the cursor comes back

    store.write_batch(run, {"eval/reward": {"step": [10, 20], "value": [0.5, "nan"]}})
    store.set_status(run, "running")
    art = store.save_artifact(run, b"w", "checkpoints/a.pt", "checkpoint", step=20)
    store.log_event(run, "eval", {"reward": 0.5}, step=20)
    store.write_batch(run, {"eval/reward": {"step": [30], "value": [0.7]}})

    points, events, cursors = _drain(store, cursors)
    assert points == {run: {"eval/reward": [(10, 0.5), (20, "nan"), (30, 0.7)]}}
    assert [(e.kind, e.run_id) for e in events] == [
        ("status", run),
        ("artifact", run),
        ("eval", run),
    ]
    assert events[0].payload == {"status": "running"}
    assert events[1].payload["path"] == art.path and events[1].payload["id"] == art.id
    assert events[2].step == 20

    # asked again from the new cursors: nothing repeats
    got, evs, again = store.changes_since(*cursors)
    assert got == {} and evs == [] and again == cursors


def test_run_filter(store: Store, make_run) -> None:
    a, b = make_run(), make_run()
    cursors = store.current_cursors()
    store.write_batch(a, {"k": {"step": [1], "value": [1.0]}})
    store.write_batch(b, {"k": {"step": [1], "value": [2.0]}})
    store.set_status(b, "running")
    points, events, _ = _drain(store, cursors, run_ids=[b])
    assert points == {b: {"k": [(1, 2.0)]}}
    assert [e.run_id for e in events] == [b]


def test_points_written_after_a_delete_are_not_missed(store: Store, make_run) -> None:
    """Deleting the run that wrote the newest chunk must not let later chunks reuse its id
    (SQLite reuses the largest rowid unless the table is AUTOINCREMENT); the live stream's cursor
    already points past it and would skip the new points."""
    keep, gone = make_run(), make_run()
    store.write_batch(keep, {"k": {"step": [1], "value": [1.0]}})
    store.write_batch(gone, {"k": {"step": [1], "value": [1.0]}})
    store.set_status(gone, "running")
    _, _, cursors = _drain(store, store.changes_since(0, 0)[2])
    store.delete_run(gone)

    store.write_batch(keep, {"k": {"step": [2], "value": [2.0]}})
    store.set_status(keep, "running")
    points, events, _ = _drain(store, cursors)
    assert points == {keep: {"k": [(2, 2.0)]}}
    assert [(e.kind, e.run_id) for e in events] == [("status", keep)]


def test_a_slower_concurrent_batch_is_not_skipped(store: Store, make_run) -> None:
    """Two writers at once (the server's thread pool): batch A takes its chunk id first but is
    still committing while batch B is stored. A reader polling meanwhile must still deliver A's
    points exactly once (with PostgreSQL's sequences, B's larger id can commit first)."""
    import threading
    import time

    import pytest

    from storage import metrics
    from storage.series import parse_points

    if store.dialect == "sqlite":
        pytest.skip("SQLite has one writer at a time (BEGIN IMMEDIATE): ids follow commit order")
    run = make_run()
    _, _, cursors = store.changes_since(*store.current_cursors())
    seen: dict = {}
    with store.write_engine.connect() as slow:
        tx = slow.begin()
        metrics.write_batch(slow, run, parse_points({"a": {"step": [1], "value": [1.0]}}))
        # B in another thread: a store that serialises writers makes it wait for A
        b = threading.Thread(
            target=store.write_batch, args=(run, {"b": {"step": [1], "value": [2.0]}})
        )
        b.start()
        time.sleep(0.5)
        first, _, cursors = _drain(store, cursors)  # the live stream polls while A is open
        tx.commit()
    b.join(timeout=patient(30))
    assert not b.is_alive()
    rest, _, _ = _drain(store, cursors)
    for part in (first, rest):
        for key, pts in part.get(run, {}).items():
            seen.setdefault(key, []).extend(pts)
    assert seen == {"a": [(1, 1.0)], "b": [(1, 2.0)]}
