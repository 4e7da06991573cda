"""Running a test's coroutine whatever else the worker process has started."""

from __future__ import annotations

import asyncio
from collections.abc import Coroutine
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

T = TypeVar("T")


def run_in_own_loop(coro: Coroutine[Any, Any, T]) -> T:
    """`asyncio.run(coro)` on a thread of its own (its result or exception returned here).
    Playwright's sync API (the session's `browser` fixture) leaves an event loop running on the
    main thread for the rest of the session, where a plain `asyncio.run` raises — so a test using
    it passed or failed by which tests its xdist worker happened to run before it."""
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="test-event-loop") as pool:
        return pool.submit(asyncio.run, coro).result()
