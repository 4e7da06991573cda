"""Running a test's coroutine whatever else the worker process has started."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Coroutine
from typing import Any, TypeVar

T = TypeVar("T")


def run_in_own_loop(coro: Coroutine[Any, Any, T]) -> T:
    """`asyncio.run(coro)` on a thread of its own. Playwright's sync API (the session's `browser`
    fixture) leaves an event loop running on the main thread for the rest of the session, where
    a plain `asyncio.run` raises — so a test using it passed or failed by which tests its xdist
    worker happened to run before it."""
    result: list[T] = []
    error: list[BaseException] = []

    def target() -> None:
        try:
            result.append(asyncio.run(coro))
        except BaseException as e:  # re-raised on the test's thread, traceback kept
            error.append(e)

    thread = threading.Thread(target=target, name="test-event-loop")
    thread.start()
    thread.join()
    if error:
        raise error[0]
    return result[0]
