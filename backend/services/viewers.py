"""The viewer launcher: viser viewers (``python -m trainer.viewer``) as child processes.

The backend never imports the viewer (it runs torch): it starts one per request on a free
loopback port, waits for the ``viewer: <url>`` line the viewer prints once it serves, and keeps
the process until it is stopped (DELETE), exits by itself (10 minutes without a browser, its
``--idle-timeout``), or the backend goes away (Linux: the child gets SIGTERM when its parent
dies). At most ``Settings.max_viewers`` run at once.
"""

from __future__ import annotations

import atexit
import contextlib
import itertools
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from backend.settings import REPO_ROOT, Settings
from storage.tracker import TRACKING_URI_ENV

START_TIMEOUT_S = 90.0  # torch import, env build, maybe recording an episode on 2 shared cores
IDLE_TIMEOUT_S = 600.0


class TooManyViewers(Exception):
    """ANYCOST_MAX_VIEWERS viewers are running already."""


class ViewerFailed(Exception):
    """The viewer process exited before serving; the message is its one-line error."""


@dataclass
class Viewer:
    id: int
    run_id: int
    mode: str
    rollout: str | None
    url: str
    state_url: str
    process: subprocess.Popen = field(repr=False)
    log_path: Path
    started_at: datetime

    @property
    def alive(self) -> bool:
        return self.process.poll() is None

    def public(self) -> dict[str, Any]:
        return {
            "id": self.id, "run_id": self.run_id, "mode": self.mode, "rollout": self.rollout,
            "url": self.url, "state_url": self.state_url, "pid": self.process.pid,
            "started_at": self.started_at.isoformat(), "ready": bool(self.url),
        }  # fmt: skip


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _die_with_parent() -> None:
    """preexec_fn: ask Linux to SIGTERM the child when the backend process dies."""
    with contextlib.suppress(Exception):
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


class ViewerManager:
    def __init__(self, settings: Settings, python: str = sys.executable) -> None:
        self.settings, self.python = settings, python
        self._viewers: dict[int, Viewer] = {}
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self.log_dir = settings.data_dir / "viewers"
        atexit.register(self.stop_all)

    def _reap(self) -> None:
        for vid in [v.id for v in self._viewers.values() if not v.alive]:
            del self._viewers[vid]

    def list(self) -> list[Viewer]:
        with self._lock:
            self._reap()
            return list(self._viewers.values())

    def start(self, run_id: int, mode: str, rollout: str | None = None) -> Viewer:
        """Launch a viewer for an existing run; TooManyViewers / ViewerFailed otherwise."""
        with self._lock:
            self._reap()
            if len(self._viewers) >= self.settings.max_viewers:
                raise TooManyViewers(
                    f"{self.settings.max_viewers} viewers are running (ANYCOST_MAX_VIEWERS); "
                    "stop one first"
                )
            vid = next(self._ids)
            self.log_dir.mkdir(parents=True, exist_ok=True)
            log_path = self.log_dir / f"viewer-{vid}-run-{run_id}.log"
            cmd = [
                self.python, "-m", "trainer.viewer", "--run", str(run_id), "--mode", mode,
                "--port", str(_free_port()), "--data-dir", str(self.settings.data_dir),
                "--idle-timeout", str(IDLE_TIMEOUT_S),
            ]  # fmt: skip
            # The database URL by environment: it may hold a password, and command lines are
            # world-readable (/proc/PID/cmdline).
            env = {**os.environ, TRACKING_URI_ENV: self.settings.database_url}
            if rollout:
                cmd += ["--rollout", rollout]
            with open(log_path, "wb") as log:
                proc = subprocess.Popen(
                    cmd, cwd=REPO_ROOT, env=env, stdin=subprocess.DEVNULL, stdout=log,
                    stderr=subprocess.STDOUT, preexec_fn=_die_with_parent,
                )  # fmt: skip
            # Reserve the slot while the child starts, so parallel requests respect the limit.
            viewer = Viewer(vid, run_id, mode, rollout, "", "", proc, log_path, datetime.now(UTC))
            self._viewers[vid] = viewer
        try:
            viewer.url, viewer.state_url = self._wait_ready(proc, log_path)
        except BaseException:
            with self._lock:
                self._viewers.pop(vid, None)
            _terminate(proc)
            raise
        return viewer

    def _wait_ready(self, proc: subprocess.Popen, log_path: Path) -> tuple[str, str]:
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            lines = log_path.read_text(errors="replace").splitlines()
            found = {k: ln.split(" ", 1)[1] for ln in lines for k in ("viewer:", "state:")
                     if ln.startswith(k + " ")}  # fmt: skip
            if len(found) == 2:
                return found["viewer:"], found["state:"]
            if proc.poll() is not None:
                errors = [ln for ln in lines if ln.startswith("error: ")]
                msg = (
                    errors[-1].removeprefix("error: ") if errors else f"exit code {proc.returncode}"
                )
                raise ViewerFailed(msg)
            time.sleep(0.1)
        raise ViewerFailed(f"the viewer did not start within {START_TIMEOUT_S:g} s")

    def stop(self, viewer_id: int) -> bool:
        with self._lock:
            viewer = self._viewers.pop(viewer_id, None)
        if viewer is None:
            return False
        _terminate(viewer.process)
        return True

    def stop_all(self) -> None:
        for v in self.list():
            self.stop(v.id)


def _terminate(proc: subprocess.Popen, grace_s: float = 5.0) -> None:
    if proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
