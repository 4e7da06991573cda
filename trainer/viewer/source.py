"""Where a viewer finds its run: the run's config, its checkpoint, rollouts and eval points.

A tracking URI as the trainer takes it: ``sqlite:///…`` / ``postgresql://…`` are read through
``storage.Store`` (with the artifact directory ``data_dir``), ``http://host:port`` through the
backend's REST API (artifact files are downloaded to a temporary directory). Everything a
user can get wrong (unknown run, no checkpoint, unknown rollout) raises ``SourceError`` with
one line saying what.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx

from trainer.scene.rollout import ARTIFACT_KIND


class SourceError(ValueError):
    """A run, checkpoint or rollout the user named that does not exist."""


@dataclass
class RunInfo:
    id: int
    task: str | None
    config: dict[str, Any]
    artifacts: list[dict[str, Any]]
    """[{"path", "kind", "step", "id"}] sorted by step"""


class RunSource:
    """Read access to one run in the store or behind the API."""

    def __init__(self, tracking_uri: str, data_dir: str | Path, run_id: int) -> None:
        from storage.tracker import redact_uri

        self.uri, self.run_id = redact_uri(tracking_uri), run_id  # self.uri: for messages only
        self._tmp: tempfile.TemporaryDirectory | None = None
        if tracking_uri.startswith(("http://", "https://")):
            from storage.protocol import CLIENT_HEADER

            headers = {CLIENT_HEADER: "viewer"}
            if token := os.environ.get("ANYCOST_API_TOKEN"):  # ANYCOST_AUTH=all: reads need it
                headers["Authorization"] = f"Bearer {token}"
            self._http = httpx.Client(
                base_url=tracking_uri.rstrip("/"), headers=headers, timeout=30.0
            )
            self._store = None
        elif tracking_uri.startswith(("sqlite:", "postgresql:", "postgres:", "postgresql+")):
            from storage.store import Store

            self._http = None
            self._store = Store(tracking_uri, data_dir)
        else:
            raise SourceError(
                f"--tracking-uri: unsupported {tracking_uri!r}; use sqlite:///…, postgresql://… "
                "or http://host:port"
            )
        self.run = self._load_run()

    # --- reading -------------------------------------------------------------------------------
    def _get(self, path: str, **params: Any) -> Any:
        assert self._http is not None
        try:
            r = self._http.get(path, params=params)
        except httpx.HTTPError as e:
            raise SourceError(f"cannot reach {self.uri}: {e}") from None
        if r.status_code == 404:
            raise SourceError(f"run {self.run_id} not found at {self.uri}")
        r.raise_for_status()
        return r

    def _load_run(self) -> RunInfo:
        from storage.errors import NotFound

        if self._store is not None:
            try:
                run = self._store.get_run(self.run_id)
                arts = [a.to_dict() for a in self._store.list_artifacts(self.run_id)]
            except NotFound:
                raise SourceError(f"run {self.run_id} not found in {self.uri}") from None
            return RunInfo(run.id, run.task, dict(run.config), arts)
        run = self._get(f"/api/runs/{self.run_id}").json()
        arts = self._get(f"/api/runs/{self.run_id}/artifacts").json()["data"]
        return RunInfo(run["id"], run.get("task"), dict(run.get("config") or {}), arts)

    def _file(self, relpath: str) -> Path:
        if self._store is not None:
            return self._store.artifact_file(self.run_id, relpath)
        if self._tmp is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="anycost-view-")
        dest = Path(self._tmp.name) / relpath.replace("/", "_")
        dest.write_bytes(self._get(f"/api/runs/{self.run_id}/files/{relpath}").content)
        return dest

    def _artifacts(self, kind: str) -> list[dict[str, Any]]:
        return [a for a in self.run.artifacts if a["kind"] == kind]

    # --- what the viewer asks for --------------------------------------------------------------
    def checkpoint(self, given: str | None = None) -> Path:
        """``given`` (a checkpoint artifact's path, else a local file), else the latest one.

        Artifacts come first, so a name the backend passes always means the run's own file.
        """
        if given:
            if any(a["path"] == given for a in self._artifacts("checkpoint")):
                return self._file(given)
            if Path(given).is_file():
                return Path(given)
            raise SourceError(f"--checkpoint: {given} is neither a checkpoint of run "
                              f"{self.run_id} nor a file")  # fmt: skip
        ckpts = self._artifacts("checkpoint")
        if not ckpts:
            raise SourceError(
                f"run {self.run_id} has no checkpoint yet (artifact kind 'checkpoint')"
            )
        return self._file(ckpts[-1]["path"])

    def rollout(self, given: str | None = None) -> Path | None:
        """``given`` (an artifact path or id of the run, else a local file), else the latest
        rollout; None if there is none. Artifacts come first, as for ``checkpoint``."""
        if given:
            for a in self.run.artifacts:
                if given in (a["path"], str(a.get("id"))):
                    return self._file(a["path"])
            if Path(given).is_file():
                return Path(given)
            raise SourceError(f"--rollout: {given} is neither a file nor an artifact of run "
                              f"{self.run_id}")  # fmt: skip
        states = self._artifacts(ARTIFACT_KIND)
        return self._file(states[-1]["path"]) if states else None

    def eval_points(self, keys: tuple[str, str]) -> list[tuple[float, float, int]]:
        """(x, y, step) of every evaluation that logged both ``keys``."""
        if self._store is not None:
            series = self._store.read_series([self.run_id], list(keys), max_points=None)
            series = series[self.run_id]
        else:
            r = self._get(
                f"/api/runs/{self.run_id}/metrics", keys=",".join(keys), max_points=10_000
            )
            series = r.json()["series"]
        if not all(k in series for k in keys):
            return []
        xs = dict(zip(series[keys[0]]["step"], series[keys[0]]["value"], strict=True))
        ys = dict(zip(series[keys[1]]["step"], series[keys[1]]["value"], strict=True))
        return [(float(xs[s]), float(ys[s]), int(s)) for s in sorted(xs.keys() & ys.keys())]

    def close(self) -> None:
        if self._store is not None:
            self._store.close()
        if self._http is not None:
            self._http.close()
        if self._tmp is not None:
            self._tmp.cleanup()
