"""How a trainer is asked to stop: SIGTERM (a cancel, the server going away) or Ctrl-C.

The first SIGTERM or SIGINT only sets `requested`; the loop then finishes its step, logs, writes
a checkpoint and the run's final status, and the handler stays installed until all of that is
stored. A repeated SIGTERM is counted and otherwise ignored: when the backend is killed with
SIGKILL the kernel's parent-death signal (PR_SET_PDEATHSIG, backend/jobs/local.py) fires each
time the orphaned trainer is handed to a new parent — first to another thread of the dying
server, then to init — so two SIGTERMs ~10 ms apart are normal, and the default action of the
second one would kill the trainer in the middle of its checkpoint.

A SIGINT after the first request is a person pressing Ctrl-C again at a terminal: it raises
KeyboardInterrupt, i.e. quit now without the checkpoint, as the "stopping" line offers.
"""

from __future__ import annotations

import signal
from types import FrameType, TracebackType
from typing import Any

SIGNALS = (signal.SIGTERM, signal.SIGINT)


class StopRequest:
    """A context manager holding the SIGTERM/SIGINT handlers (main thread only)."""

    def __init__(self) -> None:
        self.requested: str | None = None  # the first signal's name ("SIGTERM") once it came
        self.repeats = 0  # signals after the first one that were ignored
        self._old: dict[int, Any] = {}

    def __bool__(self) -> bool:
        return self.requested is not None

    def __enter__(self) -> StopRequest:
        self._old = {s: signal.signal(s, self._on_signal) for s in SIGNALS}
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        for s, handler in self._old.items():
            signal.signal(s, handler)
        self._old = {}

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        # Only flags here: printing from a handler can re-enter a write to the same stream.
        if self.requested is None:
            self.requested = signal.Signals(signum).name
            return
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.repeats += 1

    def describe(self) -> str:
        """The line printed when the loop stops for this request."""
        how = " (Ctrl-C again quits without it)" if self.requested == "SIGINT" else ""
        return f"stopping ({self.requested}): writing a checkpoint{how}"
