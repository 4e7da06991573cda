"""The live hub on its own: one poll fans out to the right subscribers; a slow one is bounded in
bytes and told to resync; a rewound run is a resync too."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import numpy as np
from support.aio import run_in_own_loop

from backend.services.live import LiveHub, Message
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
        got_a, got_all = run_in_own_loop(scenario())
    finally:
        store.close()
    assert [(m.event, m.run_id) for m in got_a] == [("metrics", a)]
    assert json.loads(got_a[0].data)["series"]["k"]["value"] == [1.0]
    kinds = sorted((m.event, m.run_id) for m in got_all)
    assert kinds == sorted([("metrics", a), ("metrics", b), ("status", b)])


def test_slow_subscriber_gets_a_resync_and_others_continue(db_url: str, tmp_path: Path) -> None:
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
        slow_msgs, fast_msgs, still_subscribed = run_in_own_loop(scenario())
    finally:
        store.close()
    # the backlog went, one resync took its place, and what came after it follows
    assert [m.event for m in slow_msgs] == ["resync", "metrics"]
    assert json.loads(slow_msgs[0].data) == {"run_id": rid, "reason": "behind"}
    assert len(fast_msgs) == 4 and all(m is not None for m in fast_msgs)
    assert still_subscribed == 2  # nobody is cut off


def test_a_reader_that_never_reads_costs_at_most_its_byte_bound(
    db_url: str, tmp_path: Path
) -> None:
    store = Store(db_url, tmp_path)
    rid = store.create_run().id
    bound = 256 << 10
    rng = np.random.default_rng(0)

    async def scenario() -> tuple[list[int], list[Message], list[Message], list[int], int]:
        hub = LiveHub(store, queue_bytes=bound)
        stalled, fast = await hub.subscribe(rid), await hub.subscribe(rid)
        peaks, fast_got, polls = [], [], []
        for batch in range(20):  # heavy ingest: each poll's message (~0.7 MB) > the bound
            steps = list(range(batch * 5000, (batch + 1) * 5000))
            store.write_batch(
                rid, {k: {"step": steps, "value": rng.random(5000).tolist()} for k in "abc"}
            )
            await hub.poll_once()
            peaks.append(stalled.queued_bytes)
            polls.append(fast.queued_bytes)  # this poll's messages, as the fast one got them
            while not fast.queue.empty():
                fast_got.append(await fast.next())
        msgs = []  # now it reads: what does the client end up with?
        while not stalled.queue.empty():
            msgs.append(await stalled.next())
        return peaks, msgs, fast_got, polls, stalled.queued_bytes

    try:
        peaks, msgs, fast_got, polls, left = run_in_own_loop(scenario())
        # unread: the first poll's output (larger than the bound), then never over the bound
        assert min(polls) > bound and peaks[0] == polls[0]
        assert max(peaks[1:]) <= bound and left == 0
        assert msgs[0].event == "resync" and json.loads(msgs[0].data)["reason"] == "behind"
        # a reader that keeps up gets every point, however large one message is
        assert {m.event for m in fast_got} == {"metrics"}
        assert max(m.size for m in fast_got) <= bound // 4  # split: the SSE layer holds a few
        got = [json.loads(m.data)["series"] for m in fast_got]
        assert sorted(st for g in got for st in g.get("a", {}).get("step", [])) == list(
            range(100_000)
        )
        # the stalled client: refetch on resync, then merge later points by step (replacing)
        curves: dict[str, dict[int, float]] = {}
        for m in msgs:
            if m.event == "resync":
                full = store.read_series(rid, max_points=None)[rid]
                curves = {k: dict(zip(s["step"], s["value"], strict=True)) for k, s in full.items()}
            else:
                for k, s in json.loads(m.data)["series"].items():
                    curves[k].update(zip(s["step"], s["value"], strict=True))
        stored = store.read_series(rid, max_points=None)[rid]
        assert {k: list(c) for k, c in curves.items()} == {k: s["step"] for k, s in stored.items()}
        assert {k: list(c.values()) for k, c in curves.items()} == {
            k: s["value"] for k, s in stored.items()
        }
        assert all(len(c) == 100_000 for c in curves.values())
    finally:
        store.close()


def test_a_rewound_run_sends_its_subscribers_a_resync(db_url: str, tmp_path: Path) -> None:
    store = Store(db_url, tmp_path)
    rid = store.create_run().id
    store.write_batch(rid, {"k": {"step": [1, 2, 3], "value": [1.0, 2.0, 3.0]}})

    async def scenario() -> list[Message | None]:
        hub = LiveHub(store)
        sub = await hub.subscribe(rid)
        store.rewind_metrics(rid, 1)
        await hub.poll_once()
        return drain(sub.queue)

    try:
        msgs = run_in_own_loop(scenario())
    finally:
        store.close()
    assert [(m.event, json.loads(m.data)) for m in msgs if m is not None] == [
        ("resync", {"run_id": rid, "reason": "rewind", "after_step": 1, "discarded": 2})
    ]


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
        msgs = run_in_own_loop(scenario())
    finally:
        store.close()
    assert [json.loads(m.data)["series"]["k"]["step"] for m in msgs] == [[2]]
