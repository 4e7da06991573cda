"""The in-memory series cache: a cached read plus what was stored since is what is stored."""

from __future__ import annotations

from pathlib import Path

from storage import Store


def test_cached_reads_see_points_written_later_by_another_store(
    store: Store, make_run, db_url: str, data_dir: Path
) -> None:
    run = make_run()
    store.write_batch(run, {"k": {"step": [1, 2, 3], "value": [1.0, 2.0, 3.0]}})
    assert store.read_series(run)[run]["k"]["step"] == [1, 2, 3]  # now cached
    other = Store(db_url, data_dir)  # a trainer writing to the same database
    try:
        other.write_batch(
            run, {"k": {"step": [5, 4], "value": [5.0, 4.0]}, "new": {"step": [1], "value": [9.0]}}
        )
    finally:
        other.close()
    got = store.read_series(run)[run]
    assert got["k"]["step"] == [1, 2, 3, 4, 5] and got["k"]["value"] == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert got["new"]["value"] == [9.0]
    assert store.read_series(run, ["k"], after_step=3)[run]["k"]["step"] == [4, 5]


def test_deleted_run_leaves_nothing_cached(store: Store, make_run) -> None:
    run = make_run()
    store.write_batch(run, {"k": {"step": [1], "value": [1.0]}})
    store.read_series(run)
    store.delete_run(run)
    assert not any(rk[0] == run for rk in store.series_cache._entries)
    again = make_run()
    store.write_batch(again, {"k": {"step": [7], "value": [7.0]}})
    assert store.read_series(again)[again]["k"]["step"] == [7]
