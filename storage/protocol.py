"""The tracker's HTTP protocol, written once: the backend mounts its routes at these paths
(backend/api/routes/runs.py, metrics.py, events.py, artifacts.py) and the tracking client's
HttpSink (storage/sinks.py) calls them. Free of FastAPI, so the trainer can import it.

Paths are FastAPI templates under API_PREFIX (`/runs/{run_id}/files/{path:path}`); `url()` fills
one in for a client.
"""

from __future__ import annotations

import re
from typing import Any
from urllib.parse import quote

API_PREFIX = "/api"
CLIENT_HEADER = "X-Anycost-Client"
"""Sent by every first-party client: the backend refuses writes that a cross-site page could send
blind (multipart, bodyless), and a page cannot add this header without a CORS preflight it never
gets (backend/api/security.py)."""

RUNS = "/runs"
RUN = "/runs/{run_id}"
RUN_PARAMS = "/runs/{run_id}/params"
RUN_METRICS = "/runs/{run_id}/metrics"
"""POST a batch (with an Idempotency-Key header: a retried batch is stored once); GET series"""
RUN_METRICS_REWIND = "/runs/{run_id}/metrics/rewind"
RUN_EVENTS = "/runs/{run_id}/events"
RUN_ARTIFACTS = "/runs/{run_id}/artifacts"
RUN_FILE = "/runs/{run_id}/files/{path:path}"

_PARAM = re.compile(r"\{(\w+)(?::(\w+))?\}")


def url(template: str, **params: Any) -> str:
    """The request path of `template` with its parameters filled in and quoted, prefix included
    (`url(RUN_FILE, run_id=3, path="a b/c.npz")` → `/api/runs/3/files/a%20b/c.npz`)."""

    def fill(m: re.Match[str]) -> str:
        # a `:path` parameter keeps its slashes; any other is one path segment
        return quote(str(params[m[1]]), safe="/" if m[2] == "path" else "")

    return API_PREFIX + _PARAM.sub(fill, template)
