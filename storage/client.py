"""The tracking client for your own scripts, public as ``anycost.start_run`` (README: "Log from
your own script").

    import anycost

    with anycost.start_run(name="lr-3e-4", experiment="my-sweep", config={"lr": 3e-4}) as run:
        for step in range(1000):
            run.log_metrics({"loss": loss, "reward": reward}, step=step)
        run.log_artifact("model.pt")

The run is created when ``start_run`` returns and shows on the dashboard at once. It ends
``succeeded`` when the ``with`` block is left normally, ``failed`` when an exception leaves it
(its message is the run's last event), and ``killed`` on Ctrl-C or SIGTERM (the script then exits
as it would have: KeyboardInterrupt, or exit status 143); ``sys.exit(0)`` in the block counts
as success, any other exit status as failure. A run used without ``with`` ends by ``run.end()``,
or at interpreter exit: ``failed`` if an uncaught exception ended the script, else ``succeeded``
(Python does not tell an exit handler the status ``sys.exit(n)`` gave: use ``with`` for that).

Underneath is the trainer's own Tracker (storage/tracker.py): ``log_*`` calls only buffer;
batches are sent from a thread, retried, and kept on disk while the server is away.
"""

from __future__ import annotations

import atexit
import signal
import sys
import tempfile
import threading
import types
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from storage.provenance import collect as collect_provenance
from storage.system_metrics import SystemSampler
from storage.tracker import Tracker, resolve_tracking_uri

DEFAULT_DATA_DIR = "./data"
"""where a script's run goes without a tracking URI: the store `make run` serves (./data)"""


class _Terminated(SystemExit):
    """SIGTERM as an exception in the main thread, so the run can be marked before exiting."""

    def __init__(self) -> None:
        super().__init__(128 + signal.SIGTERM)


def start_run(
    name: str | None = None,
    experiment: str = "default",
    config: Mapping[str, Any] | None = None,
    *,
    tags: Iterable[str] | Mapping[str, Any] = (),
    notes: str | None = None,
    tracking_uri: str | None = None,
    data_dir: str | Path = DEFAULT_DATA_DIR,
    system_metrics_every: float | None = 10.0,
) -> ActiveRun:
    """Start a run and return it (a context manager).

    ``tracking_uri``: ``http://host:port`` (a running ``anycost serve``), ``sqlite:///file.db``
    or ``postgresql://…``; default $ANYCOST_TRACKING_URI, else ``<data_dir>/anycost.db``.
    ``config`` is stored as the run's config (the dashboard's params columns); the run's
    provenance (git commit, command line, host, versions) as ``provenance.*`` params; every
    ``system_metrics_every`` seconds the process's ``sys/`` metrics (None or 0: off).
    """
    uri = resolve_tracking_uri(tracking_uri, data_dir)
    tracker = Tracker.from_uri(uri, data_dir=data_dir)
    tracker.start_run(
        name=name, experiment=experiment, config=dict(config or {}), tags=_tag_list(tags),
        notes=notes,
    )  # fmt: skip
    tracker.log_params({"provenance": collect_provenance()})
    return ActiveRun(tracker, system_metrics_every or None)


class ActiveRun:
    """One run of a script: log to it, then end it (or leave its ``with`` block)."""

    def __init__(self, tracker: Tracker, system_metrics_every: float | None = None) -> None:
        self.tracker = tracker
        assert tracker.run_id is not None
        self.id: int = tracker.run_id
        self.status: str = "running"
        self._next_step: dict[str, int] = {}
        self._previous_sigterm: Any = None
        self._previous_excepthook = sys.excepthook
        self._uncaught: BaseException | None = None
        self._sampler = None
        if system_metrics_every:
            self._sampler = SystemSampler(tracker.log_metrics, system_metrics_every)
            self._sampler.start()
        self._catch_sigterm()
        sys.excepthook = self._note_uncaught
        atexit.register(self._end_at_exit)

    # --- logging -------------------------------------------------------------------------------
    def log_metric(self, key: str, value: float, step: int | None = None) -> None:
        """One value of `key`; without `step`, the key's own counter (0, 1, 2, … after the last
        step this key was logged at)."""
        self.log_metrics({key: value}, step)

    def log_metrics(self, metrics: Mapping[str, float], step: int | None = None) -> None:
        """One value per key at `step`; without it, each key at its own next step."""
        if step is not None:
            self.tracker.log_metrics(metrics, step)
            for key in metrics:
                self._next_step[key] = int(step) + 1
            return
        for key, value in metrics.items():
            at = self._next_step.get(key, 0)
            self.tracker.log_metrics({key: value}, at)
            self._next_step[key] = at + 1

    def log_params(self, params: Mapping[str, Any]) -> None:
        """Parameters beside the run's config (nested mappings are flattened as `a.b`)."""
        self.tracker.log_params(params)

    def set_tags(self, tags: Iterable[str] | Mapping[str, Any]) -> None:
        """Add tags: strings, or a mapping whose items become `key=value` tags."""
        current = list(self.tracker.sink.get_run(self.id).get("tags") or [])  # the UI may edit too
        self.tracker.set_tags([*current, *(t for t in _tag_list(tags) if t not in current)])

    def log_artifact(
        self, path: str | Path, kind: str | None = None, name: str | None = None,
        step: int | None = None,
    ) -> str:  # fmt: skip
        """Store a file with the run (`kind` default "file"); returns its path in the run."""
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"no file at {p}")
        return self.tracker.log_artifact(p, kind=kind or "file", step=step, name=name or p.name)

    def log_image(self, name: str, image: Any, step: int | None = None) -> str:
        """An image array ([H, W] or [H, W, 1–4], uint8 or floats in [0, 1]) as a PNG artifact
        of kind "image" under images/."""
        from storage.png import write_png

        with tempfile.TemporaryDirectory() as tmp:
            file = Path(tmp) / "image.png"
            write_png(file, image)
            return self.log_artifact(file, "image", _artifact_name("images", name, step), step)

    def log_figure(self, name: str, figure: Any, step: int | None = None) -> str:
        """A matplotlib figure, saved as PNG, as an artifact of kind "figure" under figures/."""
        with tempfile.TemporaryDirectory() as tmp:
            file = Path(tmp) / "figure.png"
            figure.savefig(file, format="png")
            return self.log_artifact(file, "figure", _artifact_name("figures", name, step), step)

    # --- ending --------------------------------------------------------------------------------
    def end(self, status: str = "succeeded", message: str | None = None) -> None:
        """Send what is buffered, set the final status (with `message` as an event), close."""
        if self.status != "running":
            return
        self.status = status
        self._release()  # first: a SIGTERM from here on ends the script, not a half-ended run
        if self._sampler is not None:
            self._sampler.stop()
        try:
            if message:
                self.tracker.log_event("error" if status == "failed" else status, {"message": message})  # fmt: skip
            self.tracker.set_status(status)
        finally:
            self.tracker.close()

    def __enter__(self) -> ActiveRun:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: types.TracebackType | None
    ) -> None:  # fmt: skip
        self.end(*_outcome(exc))

    # --- signals and interpreter exit ----------------------------------------------------------
    def _catch_sigterm(self) -> None:
        # Only the main thread can install a handler, and one the script installed stays its own.
        if threading.current_thread() is not threading.main_thread():
            return
        if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
            return
        self._previous_sigterm = signal.signal(signal.SIGTERM, self._raise_terminated)

    def _raise_terminated(self, signum: int, frame: Any) -> None:
        # noted here too: a SystemExit that ends the script never reaches sys.excepthook
        self._uncaught = _Terminated()
        raise self._uncaught

    def _release(self) -> None:
        if self._previous_sigterm is not None:
            signal.signal(signal.SIGTERM, self._previous_sigterm)
            self._previous_sigterm = None
        if sys.excepthook == self._note_uncaught:
            sys.excepthook = self._previous_excepthook
        atexit.unregister(self._end_at_exit)

    def _note_uncaught(self, kind: type[BaseException], exc: BaseException, tb: Any) -> None:
        self._uncaught = exc
        self._previous_excepthook(kind, exc, tb)

    def _end_at_exit(self) -> None:
        self.end(*_outcome(self._uncaught))


def _outcome(exc: BaseException | None) -> tuple[str, str | None]:
    """(status, message) of a run the script left with `exc` (None: normally)."""
    if exc is None:
        return "succeeded", None
    if isinstance(exc, _Terminated):
        return "killed", "SIGTERM"
    if isinstance(exc, KeyboardInterrupt):
        return "killed", "KeyboardInterrupt"
    if isinstance(exc, SystemExit):  # sys.exit(): its code says how the script ended
        if exc.code in (None, 0):
            return "succeeded", None
        return "failed", f"SystemExit: exit status {exc.code}"
    return "failed", f"{type(exc).__name__}: {exc}"


def _tag_list(tags: Iterable[str] | Mapping[str, Any]) -> list[str]:
    if isinstance(tags, Mapping):
        return [f"{k}={v}" for k, v in tags.items()]
    if isinstance(tags, str):
        return [tags]
    return [str(t) for t in tags]


def _artifact_name(folder: str, name: str, step: int | None) -> str:
    stem = Path(name).stem or "image"
    return f"{folder}/{stem}.png" if step is None else f"{folder}/{stem}_step_{step}.png"
