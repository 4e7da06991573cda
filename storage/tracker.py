"""The tracking client: what a training process calls to record a run (MLflow-style methods).

`Tracker.from_uri("http://…")` sends batches to the backend from a background thread;
`Tracker.from_uri("sqlite:///…" | "postgresql://…")` writes through the store directly. Either way
`log_metrics` only appends to an in-memory buffer: a background thread cuts it into batches (by
size and by time), gives each batch an id (so a retried batch is stored once), retries with
backoff while the destination is unreachable, spills batches to a local file when the bounded
queue is full, replays the file when the destination is back, and `close` (also run at exit)
flushes everything.
"""

from __future__ import annotations

import atexit
import logging
import math
import os
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any, TypeVar

import orjson

from storage.sinks import HttpSink, SinkFull, SinkUnavailable, StoreSink, retry

log = logging.getLogger("anycost.tracker")
T = TypeVar("T")

# Where a trainer or viewer started without --tracking-uri finds its URI. The backend passes it
# there, never on the command line: a database URL may hold a password, and /proc/PID/cmdline is
# readable by every user of the machine (the environment is the process owner's alone).
TRACKING_URI_ENV = "ANYCOST_TRACKING_URI"


def redact_uri(uri: str) -> str:
    """The URI with its password (if any) replaced by ***, for messages and logs."""
    scheme, sep, rest = uri.partition("://")
    userinfo, at, hostpart = rest.rpartition("@")
    if not sep or not at or ":" not in userinfo:
        return uri
    return f"{scheme}://{userinfo.split(':', 1)[0]}:***@{hostpart}"


def resolve_tracking_uri(given: str | None, data_dir: str | Path) -> str:
    """--tracking-uri, else $ANYCOST_TRACKING_URI, else the SQLite file in the data dir."""
    return (
        given
        or os.environ.get(TRACKING_URI_ENV)
        or f"sqlite:///{(Path(data_dir) / 'anycost.db').resolve()}"
    )


class Tracker:
    def __init__(
        self,
        sink: HttpSink | StoreSink,
        *,
        spill_dir: str | Path,
        batch_points: int = 10_000,
        flush_interval_s: float = 1.0,
        max_queued_batches: int = 20,
        close_timeout_s: float = 300.0,
        call_timeout_s: float = 120.0,
    ):
        self.sink = sink
        self.run_id: int | None = None
        self.batch_points = batch_points
        self.flush_interval_s = flush_interval_s
        self.max_queued_batches = max_queued_batches
        self.close_timeout_s = close_timeout_s
        self.call_timeout_s = call_timeout_s
        self.spill_dir = Path(spill_dir)
        self._buffer: dict[str, tuple[list, list, list]] = {}
        self._buffered = 0
        self._queue: deque[tuple[str, dict]] = deque()  # (batch_id, points) ready to send
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._in_flight = 0
        self._closed = False
        self._thread: threading.Thread | None = None
        self.points_sent = 0
        self.points_spilled = 0
        """points kept in the spill file because the destination had no room (HTTP 507)"""
        self._full_warned = False
        self.last_error: str | None = None
        atexit.register(self.close)

    # ---- construction ------------------------------------------------------------------------
    @classmethod
    def from_uri(
        cls, uri: str, *, data_dir: str | Path | None = None, token: str | None = None, **opts: Any
    ) -> Tracker:
        """A tracker for `http(s)://host:port`, `sqlite:///file.db` or `postgresql://…`."""
        token = token or os.environ.get("ANYCOST_API_TOKEN")
        if uri.startswith(("http://", "https://")):
            data_dir = Path(data_dir or "./data")
            return cls(HttpSink(uri, token), spill_dir=data_dir / "spill", **opts)
        if uri.startswith(("sqlite:", "postgresql:", "postgres:", "postgresql+")):
            from storage.migrate import upgrade
            from storage.store import Store

            if data_dir is None:
                data_dir = _sqlite_dir(uri) or Path("./data")
            upgrade(uri)
            store = Store(uri, data_dir)
            return cls(StoreSink(store), spill_dir=Path(data_dir) / "spill", **opts)
        raise ValueError(
            f"unsupported tracking URI {uri!r}: use http://host:port, sqlite:///path.db or postgresql://…"
        )

    # ---- runs --------------------------------------------------------------------------------
    def start_run(
        self,
        name: str | None = None,
        experiment: str = "default",
        config: Mapping[str, Any] | None = None,
        task: str | None = None,
        method: str | None = None,
        seed: int | None = None,
        tags: Sequence[str] = (),
        run_id: int | None = None,
        notes: str | None = None,
        started_at: datetime | None = None,
    ) -> int:
        """Create a run, or attach to run `run_id` (a job's run, or one being resumed);
        `started_at` (with its zone) is an imported run's original start."""
        if run_id is not None:
            self.run_id = int(self._call(lambda: self.sink.get_run(int(run_id)))["id"])
        else:
            fields: dict[str, Any] = {
                "name": name,
                "experiment": experiment,
                "config": dict(config or {}),
                "task": task,
                "method": method,
                "seed": seed,
                "tags": list(tags),
                "notes": notes,
                "status": "running",
            }
            if started_at is not None:
                fields["started_at"] = started_at
            self.run_id = int(self._call(lambda: self.sink.create_run(**fields))["id"])
        self._replay_spilled()
        return self.run_id

    def find_runs(self, filter: str, limit: int = 10_000) -> list[dict]:
        """Up to ``limit`` runs matching the filter language (storage/run_filter.py), archived
        ones too, newest first."""
        return self._call(lambda: self.sink.find_runs(filter, limit))

    def _need_run(self) -> int:
        if self.run_id is None:
            raise RuntimeError("call start_run() first")
        return self.run_id

    def rewind(self, step: int) -> int:
        """Forget this run's metric points after `step`; returns how many were stored.

        For a resume from a checkpoint at `step`: the steps after it are logged again, so what an
        earlier attempt stored for them would otherwise be there twice. Everything buffered or
        spilled so far (an earlier attempt's spill file included) is sent first, so none of it
        can arrive after the rewind.
        """
        run = self._need_run()
        if not self.flush():
            raise SinkUnavailable(
                f"could not send the buffered points before rewinding: {self.last_error}"
            )
        return int(self._call(lambda: self.sink.rewind_metrics(run, int(step))))

    def log_params(self, params: Mapping[str, Any]) -> None:
        run = self._need_run()
        self._call(lambda: self.sink.log_params(run, dict(params)))

    def set_status(self, status: str, ended_at: datetime | None = None) -> None:
        """Metrics logged before the status change are stored before it (flush first);
        `ended_at` (with an ended status) is an imported run's original end."""
        run = self._need_run()
        self.flush()
        self._call(lambda: self.sink.set_status(run, status, ended_at))

    def set_tags(self, tags: Sequence[str]) -> None:
        """Replace the run's tags."""
        run = self._need_run()
        self._call(lambda: self.sink.set_tags(run, list(tags)))

    def log_event(
        self, kind: str, payload: Mapping[str, Any] | None = None, step: int | None = None
    ):
        run = self._need_run()
        self._call(lambda: self.sink.log_event(run, kind, dict(payload or {}), step))

    def log_artifact(
        self,
        local_path: str | Path,
        *,
        kind: str,
        step: int | None = None,
        metadata: Mapping[str, Any] | None = None,
        name: str | None = None,
    ) -> str:
        run = self._need_run()
        path = name or Path(local_path).name
        art = self._call(
            lambda: self.sink.save_artifact(
                run, str(local_path), path, kind, step, dict(metadata or {})
            )
        )
        return art["path"]

    def list_artifacts(self, kind: str | None = None) -> list[dict]:
        run = self._need_run()
        return self._call(lambda: self.sink.list_artifacts(run, kind))

    def download_artifact(self, path: str, dest_dir: str | Path) -> str:
        run = self._need_run()
        return self._call(lambda: self.sink.download_artifact(run, path, str(dest_dir)))

    def _call(self, fn: Callable[[], T]) -> T:
        return retry(fn, deadline_s=self.call_timeout_s)

    # ---- metrics -----------------------------------------------------------------------------
    def log_metrics(
        self, metrics: Mapping[str, float], step: int, wall_time: float | None = None
    ) -> None:
        """Buffer one value per key at `step`; cheap (no I/O on the caller's thread)."""
        self._need_run()
        t = time.time() if wall_time is None else wall_time
        step = int(step)
        if not 0 <= step < 2**63:
            raise ValueError(f"step must be an integer >= 0, got {step}")
        clean: dict[str, float | str] = {}
        for k, v in metrics.items():
            if not isinstance(k, str) or not k.strip() or len(k) > 250:
                raise ValueError(f"metric key must be a non-empty string of <= 250 chars: {k!r}")
            x = float(v)
            # JSON (and orjson) write inf and nan as null: send the API's strings instead
            clean[k] = (
                x if math.isfinite(x) else ("nan" if x != x else ("inf" if x > 0 else "-inf"))
            )
        with self._lock:
            if self._closed:
                raise RuntimeError("tracker is closed")
            for k, value in clean.items():
                cols = self._buffer.get(k)
                if cols is None:
                    cols = self._buffer[k] = ([], [], [])
                cols[0].append(int(step))
                cols[1].append(value)
                cols[2].append(t)
            self._buffered += len(metrics)
            if self._buffered >= self.batch_points:
                self._cut_batch()
            self._ensure_thread()
            self._wake.notify()

    def _cut_batch(self) -> None:
        """Move the buffer into the send queue as one batch (lock held)."""
        if not self._buffered:
            return
        points = {
            k: {"step": s, "value": v, "wall_time": w} for k, (s, v, w) in self._buffer.items()
        }
        self._buffer, self._buffered = {}, 0
        if len(self._queue) >= self.max_queued_batches:
            self._spill(uuid.uuid4().hex, points)  # bounded memory while the server is away
        else:
            self._queue.append((uuid.uuid4().hex, points))

    def _ensure_thread(self) -> None:
        if self._thread is None or not self._thread.is_alive():
            self._thread = threading.Thread(target=self._run, name="anycost-tracker", daemon=True)
            self._thread.start()

    def _run(self) -> None:
        last_cut = time.monotonic()
        wait = 0.2
        while True:
            with self._lock:
                if not self._queue and not self._closed:
                    timeout = max(0.0, self.flush_interval_s - (time.monotonic() - last_cut))
                    self._wake.wait(timeout)
                    if time.monotonic() - last_cut >= self.flush_interval_s or self._closed:
                        self._cut_batch()
                        last_cut = time.monotonic()
                if not self._queue:
                    if self._closed:
                        return
                    continue
                batch_id, points = self._queue[0]
                self._in_flight += 1
            try:
                self.points_sent += self.sink.write_batch(self._need_run(), points, batch_id)
                wait = 0.2
                self._full_warned = False
                with self._lock:
                    self._queue.popleft()
                    self._in_flight -= 1
                    self._wake.notify_all()
                self._replay_spilled()
            except SinkUnavailable as e:
                with self._lock:
                    self._in_flight -= 1
                self.last_error = str(e)
                time.sleep(wait)
                wait = min(5.0, wait * 2)
            except SinkFull as e:  # no room there: keep the batch here, do not retry it forever
                self.last_error = str(e)
                self._spill_loudly(batch_id, points, e)  # before popping: flush() waits for it
                with self._lock:
                    self._queue.popleft()
                    self._in_flight -= 1
                    self._wake.notify_all()
            except Exception as e:  # a batch the server refuses will never succeed: drop it, loudly
                log.error("metrics batch %s rejected and dropped: %s", batch_id, e)
                self.last_error = str(e)
                with self._lock:
                    self._queue.popleft()
                    self._in_flight -= 1
                    self._wake.notify_all()

    # ---- spill file --------------------------------------------------------------------------
    def _spill_path(self) -> Path:
        return self.spill_dir / f"run-{self.run_id}-{os.getpid()}.jsonl"

    def _spill(self, batch_id: str, points: dict) -> None:
        self.spill_dir.mkdir(parents=True, exist_ok=True)
        with open(self._spill_path(), "ab") as f:
            f.write(orjson.dumps({"batch_id": batch_id, "points": points}) + b"\n")

    def _spill_loudly(self, batch_id: str, points: dict, why: Exception) -> None:
        """Spill a batch the destination refused for lack of room, saying so once per episode."""
        n = sum(len(c["step"]) for c in points.values())
        try:
            self._spill(batch_id, points)
        except OSError as e:
            log.error(
                "metrics batch %s (%d points) lost: %s, and spilling failed: %s",
                batch_id,
                n,
                why,
                e,
            )
            return
        self.points_spilled += n
        if not self._full_warned:
            self._full_warned = True
            log.warning(
                "%s; metrics are kept in %s and sent again after the next successful write "
                "or when the run is resumed",
                why,
                self._spill_path(),
            )

    def _replay_spilled(self) -> None:
        """Queue batches spilled by this run (this process or an earlier one) for sending again."""
        if self.run_id is None or not self.spill_dir.exists():
            return
        with self._lock:
            if len(self._queue) >= self.max_queued_batches:
                return
            files = sorted(self.spill_dir.glob(f"run-{self.run_id}-*.jsonl"))
            for path in files:
                taken = path.with_suffix(".replaying")
                try:
                    path.rename(taken)
                except OSError:
                    continue
                for line in taken.read_bytes().splitlines():
                    if line.strip():
                        rec = orjson.loads(line)
                        self._queue.append((rec["batch_id"], rec["points"]))
                taken.unlink()
            if files:
                self._ensure_thread()
                self._wake.notify()

    # ---- shutdown ----------------------------------------------------------------------------
    def pending_points(self) -> int:
        with self._lock:
            queued = sum(len(c["step"]) for _, p in self._queue for c in p.values())
            return self._buffered + queued

    def flush(self, timeout_s: float | None = None) -> bool:
        """Send everything buffered so far; True when all of it is stored."""
        if self.run_id is None:
            return True
        deadline = time.monotonic() + (self.close_timeout_s if timeout_s is None else timeout_s)
        with self._lock:
            self._cut_batch()
            self._ensure_thread()
            self._wake.notify()
            while self._queue:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._wake.wait(min(left, 0.5))
        return True

    def close(self) -> None:
        """Flush (waiting up to close_timeout_s), then spill whatever could not be sent."""
        if self._closed:
            return
        done = self.flush()
        with self._lock:
            self._closed = True
            self._wake.notify_all()
            leftover = list(self._queue) if not done else []
            self._queue.clear()
        if self._thread is not None:
            self._thread.join(timeout=5)
        for batch_id, points in leftover:
            self._spill(batch_id, points)
        if leftover:
            log.warning(
                "tracker closed with %d batches unsent; kept in %s",
                len(leftover),
                self._spill_path(),
            )
        self.sink.close()
        atexit.unregister(self.close)

    def __enter__(self) -> Tracker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _sqlite_dir(uri: str) -> Path | None:
    if not uri.startswith("sqlite:///"):
        return None
    path = uri[len("sqlite:///") :]
    return Path(path).expanduser().parent if path and path != ":memory:" else None
