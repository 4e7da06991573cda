"""The server under test, for every test folder and the benchmarks: in process or as a child.

`local_client(app)` is a TestClient that talks to an app as a first-party client on this machine
does. `ServerProcess.start()` runs a real `anycost serve` (SQLite under a data dir) on a loopback
port and returns once /api/health answers; its `client` speaks to it (the interface of a
TestClient, so helpers work on both); `stop()` sends SIGTERM and kills after a grace period. The
same port and data dir start it again after a SIGKILL (crash-recovery tests do that).
`wait_healthy` works for any server that must answer 200 on a URL (bench/mlflow_peer.py uses it
for MLflow).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import httpx

from storage.protocol import CLIENT_HEADER
from support.paths import REPO
from support.patience import patient

# A developer's own database or token in the environment must not leak into a throwaway server:
# it would write to their database, or answer 401 to the unauthenticated test clients.
CLEARED_ENV = ("ANYCOST_DATABASE_URL", "ANYCOST_API_TOKEN")
LOG_TAIL = 3000  # characters of the log quoted when a server fails to come up
# What a first-party client sends: backend/api/security.py refuses a write that has neither a JSON
# body nor this header (multipart uploads, bodyless actions), as a cross-site form could send it.
CLIENT_HEADERS = {CLIENT_HEADER: "tests"}


def local_client(app: Any, **kwargs: Any) -> Any:
    """A fastapi TestClient that talks to `app` as a first-party client on this machine would:
    Host 127.0.0.1 (TestClient's own "testserver" is not a name the server answers to), from a
    loopback address, with CLIENT_HEADERS."""
    from fastapi.testclient import TestClient

    kwargs.setdefault("base_url", "http://127.0.0.1")
    kwargs.setdefault("client", ("127.0.0.1", 50000))
    headers = {**CLIENT_HEADERS, **kwargs.pop("headers", {})}
    return TestClient(app, headers=headers, **kwargs)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_healthy(url: str, proc: subprocess.Popen, log_path: Path, timeout: float) -> None:
    """Poll `url` until it answers 200; RuntimeError (quoting the log's tail) if `proc` exits
    first or `patient(timeout)` seconds pass. The process is left running either way: the caller
    owns it."""
    timeout = patient(timeout)
    deadline = time.monotonic() + timeout
    while True:
        if proc.poll() is not None:
            raise RuntimeError(
                f"server exited with {proc.returncode} before {url} answered:\n{_tail(log_path)}"
            )
        try:
            if httpx.get(url, timeout=1).status_code == 200:
                return
        except httpx.TransportError:
            pass  # not listening yet
        if time.monotonic() > deadline:
            raise RuntimeError(f"{url} did not answer within {timeout:g} s:\n{_tail(log_path)}")
        time.sleep(0.1)


def _tail(log_path: Path) -> str:
    try:
        return log_path.read_text(errors="replace")[-LOG_TAIL:]
    except OSError:
        return f"(no log at {log_path})"


@dataclass
class ServerProcess:
    """One `anycost serve` child process, its port, data dir and log file."""

    process: subprocess.Popen
    port: int
    data_dir: Path
    log: Path
    log_offset: int = field(default=0, repr=False)  # where this start's output begins in `log`

    @classmethod
    def start(
        cls,
        data_dir: Path,
        port: int | None = None,
        log: Path | None = None,
        env: Mapping[str, str] | None = None,
        args: Sequence[str] = (),
        timeout: float = 60,
    ) -> ServerProcess:
        """Launch on `port` (a free one if None) over `data_dir`, logging to `log` (default
        `server-{port}.log` beside the data dir; appended to, so a restart keeps the first
        start's output); `env` is added to this process's environment minus CLEARED_ENV, `args`
        to the command line. Returns once /api/health answers; kills the process if it never does."""
        port = port or free_port()
        data_dir.mkdir(parents=True, exist_ok=True)
        log = log or data_dir.parent / f"server-{port}.log"
        cmd = [sys.executable, "-m", "backend.cli", "serve", "--port", str(port)]
        cmd += ["--data-dir", str(data_dir), *args]
        child_env = {k: v for k, v in os.environ.items() if k not in CLEARED_ENV}
        child_env["ANYCOST_ENV_FILE"] = ""  # nor a developer's .env in the repo root
        child_env.update(env or {})
        offset = log.stat().st_size if log.exists() else 0
        # A file, not a pipe: uvicorn's access log would fill a pipe that nobody reads.
        with open(log, "a") as out:
            proc = subprocess.Popen(
                cmd, cwd=REPO, env=child_env, stdout=out, stderr=subprocess.STDOUT
            )
        server = cls(proc, port, data_dir, log, offset)
        try:
            wait_healthy(f"{server.url}/api/health", proc, log, timeout)
        except BaseException:
            server.kill()
            raise
        return server

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @cached_property
    def client(self) -> httpx.Client:
        """An httpx client on this server, as a first-party client (CLIENT_HEADERS); closed by
        stop() and kill()."""
        return httpx.Client(base_url=self.url, headers=CLIENT_HEADERS, timeout=patient(30))

    @property
    def database_url(self) -> str:
        return f"sqlite:///{self.data_dir / 'anycost.db'}"

    @property
    def first_line(self) -> str:
        """The first line this start printed (`anycost dashboard: <url>`)."""
        with open(self.log, errors="replace") as f:
            f.seek(self.log_offset)
            return f.readline().rstrip("\n")

    def stop(self, grace: float = 40) -> None:
        """SIGTERM, then SIGKILL if it has not exited after `grace` seconds (40: the server's own
        shutdown first SIGTERMs its trainers and waits for their checkpoints)."""
        self._close_client()
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                self.kill()

    def kill(self) -> None:
        """SIGKILL (what a crash looks like) and reap it."""
        self._close_client()
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()

    def _close_client(self) -> None:
        if "client" in self.__dict__:  # made on first use (cached_property)
            self.__dict__.pop("client").close()
