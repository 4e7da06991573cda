"""The live hub on its own: one poll fans out to the right subscribers, a slow one is cut off."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

from backend.live import LiveHub, Message
from storage import Store


def drain(queue: asyncio.Queue) -> list[Message | None]:
    out = []
    while not queue.empty():
        out.append(queue.get_nowait())
    return out


def test_one_poll_fans_out_by_run(db_url: str, tmp_path: Path) -> None:
    store = Store(db_url, tmp_path)
    a, b = store.create_run().id, store.create_run().id

    async def scenario() -> tuple[list, list]:
        hub = LiveHub(store)
        only_a, every = await hub.subscribe(a), await hub.subscribe(None)
        store.write_batch(a, {"k": {"step": [1], "value": [1.0]}})
        store.write_batch(b, {"k": {"step": [1], "value": [2.0]}})
        store.set_status(b, "running")
        await hub.poll_once()
        return drain(only_a.queue), drain(every.queue)

    try:
        got_a, got_all = asyncio.run(scenario())
    finally:
        store.close()
    assert [(m.event, m.run_id) for m in got_a] == [("metrics", a)]
    assert json.loads(got_a[0].data)["series"]["k"]["value"] == [1.0]
    kinds = sorted((m.event, m.run_id) for m in got_all)
    assert kinds == sorted([("metrics", a), ("metrics", b), ("status", b)])


def test_slow_subscriber_is_cut_off_and_others_continue(db_url: str, tmp_path: Path) -> None:
    store = Store(db_url, tmp_path)
    rid = store.create_run().id

    async def scenario() -> tuple[list, list, int]:
        hub = LiveHub(store, queue_size=2)
        slow, fast = await hub.subscribe(rid), await hub.subscribe(rid)
        received = []
        for step in range(4):
            store.write_batch(rid, {"k": {"step": [step], "value": [float(step)]}})
            await hub.poll_once()
            received += drain(fast.queue)  # the fast reader keeps up; the slow one never reads
        return drain(slow.queue), received, len(hub._subs)

    try:
        slow_msgs, fast_msgs, still_subscribed = asyncio.run(scenario())
    finally:
        store.close()
    assert slow_msgs[-1] is None  # the end marker: its stream closes and the browser reconnects
    assert len(fast_msgs) == 4 and all(m is not None for m in fast_msgs)
    assert still_subscribed == 1


def test_nothing_is_replayed_after_everyone_left(db_url: str, tmp_path: Path) -> None:
    store = Store(db_url, tmp_path)
    rid = store.create_run().id

    async def scenario() -> list:
        hub = LiveHub(store)
        first = await hub.subscribe(rid)
        hub.unsubscribe(first)
        await hub.poll_once()  # nobody listens: the hub forgets where it was
        store.write_batch(rid, {"k": {"step": [1], "value": [1.0]}})  # while the page is closed
        again = await hub.subscribe(rid)
        store.write_batch(rid, {"k": {"step": [2], "value": [2.0]}})
        await hub.poll_once()
        return drain(again.queue)

    try:
        msgs = asyncio.run(scenario())
    finally:
        store.close()
    assert [json.loads(m.data)["series"]["k"]["step"] for m in msgs] == [[2]]
