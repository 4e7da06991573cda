"""Server settings, read from the environment (prefix ANYCOST_) by pydantic-settings.

One object holds every knob of the backend; the CLI builds it from its flags, the environment
and a `.env` file (`env_file()`), and the tests build it by hand, so nothing else reads
os.environ for it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

# The dashboard's build output (`npm run build` in frontend/) lives beside the backend.
REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_FRONTEND_DIST = REPO_ROOT / "frontend" / "dist"


ENV_FILE_ENV = "ANYCOST_ENV_FILE"
"""names the settings file the CLI reads (default `.env` in the current directory; empty: none)"""


def env_file() -> Path | None:
    """The dotenv file `anycost serve`/`worker` read settings from, under the environment: a
    secret (the API token, a database password) can live there instead of on a command line or in
    a shell's history. A file that does not exist is no error: it is simply not read."""
    name = os.environ.get(ENV_FILE_ENV, ".env")
    return Path(name) if name else None


class Settings(BaseSettings):
    """Configuration of one anycost server."""

    model_config = SettingsConfigDict(env_prefix="ANYCOST_", extra="ignore")

    data_dir: Path = Path("./data")
    """where the SQLite file (by default) and the runs' artifact directories live"""
    database_url: str = ""
    """SQLAlchemy URL; empty means sqlite:///<data_dir>/anycost.db"""
    host: str = "127.0.0.1"
    """interface to bind; loopback unless you mean to expose the server"""
    port: int = Field(8000, ge=0, le=65535)
    """TCP port (0 picks a free one)"""
    api_token: str | None = None
    """when set, requests need `Authorization: Bearer <token>`: writes, and reads too with
    auth=all (backend/api/security.py)"""
    auth: Literal["writes", "all"] | None = None
    """with a token: which requests under /api need it, `writes` or `all` (default: all)"""
    allowed_hosts: str = ""
    """Host names the server answers to besides loopback and a specific `host`, comma-separated
    (`*`: any); other Host headers get 400, which stops DNS-rebinding pages"""
    allowed_origins: str = ""
    """origins (`https://lab.example:8443`) besides the server's own whose pages may write,
    comma-separated; writes from other origins get 403"""
    frontend_dist: Path = DEFAULT_FRONTEND_DIST
    """built dashboard served at /; a placeholder page is shown when it is missing"""
    stream_poll_interval: float = Field(0.2, gt=0, le=10)
    """seconds between two polls of the store by the live-stream task"""
    stream_queue_size: int = Field(1000, ge=1)
    """messages buffered per SSE subscriber; past it (or stream_queue_bytes) its backlog is
    replaced by one `resync` event and the client refetches"""
    stream_queue_bytes: int = Field(2 << 20, ge=64 << 10)
    """bytes of messages left unread per SSE subscriber (default 2 MiB): a slow client costs the
    server about this much (plus the message being sent), then gets a `resync` event instead"""
    max_body_bytes: int = Field(64 * 1024 * 1024, ge=1024)
    """largest metrics request body accepted, in bytes (413 beyond it)"""
    max_viewers: int = Field(4, ge=1)
    """viser viewers (backend/services/viewers.py) running at once; 429 beyond it (ANYCOST_MAX_VIEWERS)"""

    # -- jobs (backend/jobs) ------------------------------------------------------------------
    executor: Literal["local", "ray", "off"] = "local"
    """who runs queued jobs: local subprocesses, a Ray cluster, or off (this server only queues
    them; `anycost worker` processes on the same database run them)"""
    max_jobs: int = Field(default_factory=lambda: os.cpu_count() or 1, ge=1)
    """jobs this server runs at once (default: the machine's cores)"""
    on_lost: Literal["requeue", "fail"] = "requeue"
    """what happens to a job whose process is gone after a crash: resume it, or fail it"""
    cancel_grace: float = Field(30.0, gt=0)
    """seconds between SIGTERM (the trainer checkpoints) and SIGKILL when a job is cancelled"""
    heartbeat_interval: float = Field(5.0, gt=0)
    """seconds between two heartbeats of the running jobs"""
    lost_after: float = Field(60.0, gt=0)
    """a job whose heartbeat is older than this (seconds) counts as lost"""
    scheduler_poll_interval: float = Field(1.0, gt=0, le=60)
    """seconds between two passes of the scheduler over its jobs and the queue"""
    job_tracking_uri: str = ""
    """where job trainers report; empty: straight to database_url, so a trainer keeps logging
    and checkpointing while this server restarts (set http://host:port for remote Ray nodes)"""
    ray_address: str | None = None
    """Ray dashboard address for the ray executor, e.g. http://127.0.0.1:8265 (unset: RAY_ADDRESS)"""
    ray_python: str = "python"
    """the Python interpreter (with anycost installed) on the Ray nodes"""

    @model_validator(mode="after")
    def _fill_database_url(self) -> Settings:
        # Absolute paths so that the URL, the log lines and the artifact root agree even
        # if the process later changes directory.
        self.data_dir = self.data_dir.expanduser().resolve()
        if not self.database_url:
            self.database_url = f"sqlite:///{self.data_dir / 'anycost.db'}"
        if not self.api_token:
            self.api_token = None
        if self.auth is None:
            self.auth = "all" if self.api_token else "writes"
        return self

    @property
    def database_kind(self) -> str:
        """The dialect named by the URL: "sqlite" or "postgresql"."""
        scheme = self.database_url.split(":", 1)[0]
        return scheme.split("+", 1)[0]

    @property
    def dashboard_url(self) -> str:
        """The URL printed when the server starts."""
        return f"http://{self.host}:{self.port}/"
