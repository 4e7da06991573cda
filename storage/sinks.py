"""Where a Tracker's data goes: straight into a Store, or over HTTP to the backend.

Both sinks offer the same small set of calls; the Tracker adds buffering and batching on top.
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import httpx
import orjson

from storage import protocol
from storage.errors import NotFound, StorageError, storage_full_reason
from storage.protocol import CLIENT_HEADER, url

if TYPE_CHECKING:
    from storage.store import Store

T = TypeVar("T")


class SinkUnavailable(StorageError):
    """The destination cannot be reached right now (worth retrying)."""


class SinkFull(StorageError):
    """The destination has no room (HTTP 507, a full or read-only disk): retrying soon will not
    help, so the tracker keeps the data in its local spill file instead."""


class StoreSink:
    """Writes through storage.Store (sqlite:/// or postgresql:// tracking URIs)."""

    def __init__(self, store: Store):  # imported lazily by the tracker
        self.store = store

    def create_run(self, **fields: Any) -> dict:
        return self.store.create_run(**fields).to_dict()

    def get_run(self, run_id: int) -> dict:
        return self.store.get_run(run_id).to_dict()

    def find_runs(self, filter: str, limit: int = 10_000) -> list[dict]:
        runs, _ = self.store.list_runs(filter=filter, archived="include", limit=limit)
        return [r.to_dict() for r in runs]

    def write_batch(self, run_id: int, points: dict, batch_id: str) -> int:
        from sqlalchemy.exc import OperationalError

        try:
            return self.store.write_batch(run_id, points, batch_id=batch_id)
        except OperationalError as e:  # unreachable, restarting, locked past busy_timeout
            if (reason := storage_full_reason(e)) is not None:
                raise SinkFull(f"database cannot store more: {reason}") from e
            raise SinkUnavailable(f"database unavailable: {e}") from e

    def rewind_metrics(self, run_id: int, after_step: int) -> int:
        from sqlalchemy.exc import OperationalError

        try:
            return self.store.rewind_metrics(run_id, after_step)
        except OperationalError as e:
            raise SinkUnavailable(f"database unavailable: {e}") from e

    def log_params(self, run_id: int, params: dict) -> None:
        self.store.log_params(run_id, params)

    def set_status(self, run_id: int, status: str, ended_at: datetime | None = None) -> None:
        self.store.set_status(run_id, status, ended_at)

    def set_tags(self, run_id: int, tags: list[str]) -> None:
        self.store.update_run(run_id, tags=tags)

    def log_event(self, run_id: int, kind: str, payload: dict, step: int | None) -> None:
        self.store.log_event(run_id, kind, payload, step)

    def save_artifact(
        self, run_id: int, local_path: str, path: str, kind: str, step, metadata
    ) -> dict:
        return self.store.save_artifact(run_id, local_path, path, kind, step, metadata).to_dict()

    def list_artifacts(self, run_id: int, kind: str | None) -> list[dict]:
        return [a.to_dict() for a in self.store.list_artifacts(run_id, kind)]

    def download_artifact(self, run_id: int, path: str, dest_dir: str) -> str:
        return str(self.store.artifact_file(run_id, path))

    def close(self) -> None:
        self.store.close()


class HttpSink:
    """Talks to the backend's REST API (http:// tracking URIs) at storage/protocol.py's paths."""

    def __init__(self, base_url: str, token: str | None = None, timeout: float = 30.0):
        headers = {CLIENT_HEADER: "tracker"}
        if token:
            headers["Authorization"] = f"Bearer {token}"
        self.base = base_url.rstrip("/")
        self.client = httpx.Client(base_url=self.base, headers=headers, timeout=timeout)

    def _call(self, method: str, path: str, **kw: Any) -> httpx.Response:
        try:
            r = self.client.request(method, path, **kw)
        except httpx.TransportError as e:  # refused, reset, timed out: the server may come back
            raise SinkUnavailable(f"{self.base} unreachable: {e}") from e
        if r.status_code == 507:
            raise SinkFull(f"{method} {path}: HTTP 507: {_detail(r)}")
        if r.status_code >= 500 or r.status_code in (408, 429, 503):
            raise SinkUnavailable(f"{method} {path}: HTTP {r.status_code}")
        if r.status_code == 404:
            raise NotFound(_detail(r))
        if r.status_code >= 400:
            raise StorageError(f"{method} {path}: HTTP {r.status_code}: {_detail(r)}")
        return r

    def create_run(self, **fields: Any) -> dict:
        body = {k: v.isoformat() if isinstance(v, datetime) else v for k, v in fields.items()}
        return self._call("POST", url(protocol.RUNS), json=body).json()

    def get_run(self, run_id: int) -> dict:
        return self._call("GET", url(protocol.RUN, run_id=run_id)).json()

    def find_runs(self, filter: str, limit: int = 10_000) -> list[dict]:
        query = {"filter": filter, "archived": "include", "limit": limit}
        return self._call("GET", url(protocol.RUNS), params=query).json()["data"]

    def write_batch(self, run_id: int, points: dict, batch_id: str) -> int:
        r = self._call(
            "POST",
            url(protocol.RUN_METRICS, run_id=run_id),
            content=orjson.dumps(points),
            headers={"Content-Type": "application/json", "Idempotency-Key": batch_id},
        )
        return int(r.json().get("written", 0))

    def rewind_metrics(self, run_id: int, after_step: int) -> int:
        body = {"after_step": after_step}
        r = self._call("POST", url(protocol.RUN_METRICS_REWIND, run_id=run_id), json=body)
        return int(r.json().get("discarded", 0))

    def log_params(self, run_id: int, params: dict) -> None:
        self._call("POST", url(protocol.RUN_PARAMS, run_id=run_id), json={"params": params})

    def set_status(self, run_id: int, status: str, ended_at: datetime | None = None) -> None:
        body = {"status": status}
        if ended_at is not None:
            body["ended_at"] = ended_at.isoformat()
        self._call("PATCH", url(protocol.RUN, run_id=run_id), json=body)

    def set_tags(self, run_id: int, tags: list[str]) -> None:
        self._call("PATCH", url(protocol.RUN, run_id=run_id), json={"tags": tags})

    def log_event(self, run_id: int, kind: str, payload: dict, step: int | None) -> None:
        self._call(
            "POST",
            url(protocol.RUN_EVENTS, run_id=run_id),
            json={"kind": kind, "payload": payload, "step": step},
        )

    def save_artifact(
        self, run_id: int, local_path: str, path: str, kind: str, step, metadata
    ) -> dict:
        data = {"path": path, "kind": kind, "metadata": json.dumps(metadata or {})}
        if step is not None:
            data["step"] = str(step)
        with open(local_path, "rb") as f:
            files = {"file": (Path(path).name, f, "application/octet-stream")}
            return self._call(
                "POST", url(protocol.RUN_ARTIFACTS, run_id=run_id), data=data, files=files
            ).json()

    def list_artifacts(self, run_id: int, kind: str | None) -> list[dict]:
        params = {"kind": kind} if kind else {}
        return self._call("GET", url(protocol.RUN_ARTIFACTS, run_id=run_id), params=params).json()[
            "data"
        ]

    def download_artifact(self, run_id: int, path: str, dest_dir: str) -> str:
        dest = Path(dest_dir) / path
        dest.parent.mkdir(parents=True, exist_ok=True)
        file_url = url(protocol.RUN_FILE, run_id=run_id, path=path)
        try:
            with self.client.stream("GET", file_url) as r:
                if r.status_code == 404:
                    raise NotFound(f"artifact {path!r} of run {run_id} not found")
                if r.status_code >= 400:
                    raise StorageError(f"GET {file_url}: HTTP {r.status_code}")
                tmp = dest.with_name(dest.name + ".part")
                with open(tmp, "wb") as f:
                    for chunk in r.iter_bytes(1 << 20):
                        f.write(chunk)
                shutil.move(tmp, dest)
        except httpx.TransportError as e:
            raise SinkUnavailable(f"{self.base} unreachable: {e}") from e
        return str(dest)

    def close(self) -> None:
        self.client.close()


def _detail(r: httpx.Response) -> str:
    try:
        d = r.json().get("detail")
    except ValueError:
        return r.text[:300]
    return d if isinstance(d, str) else json.dumps(d)[:500]


def retry(
    fn: Callable[[], T], *, deadline_s: float, first_wait: float = 0.2, max_wait: float = 5.0
) -> T:
    """Call `fn` until it stops raising SinkUnavailable or `deadline_s` passes (then re-raise)."""
    wait, start = first_wait, time.monotonic()
    while True:
        try:
            return fn()
        except SinkUnavailable:
            if time.monotonic() - start + wait > deadline_s:
                raise
            time.sleep(wait)
            wait = min(max_wait, wait * 2)
