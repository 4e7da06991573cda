"""A tiny read-only HTTP endpoint on 127.0.0.1 with the viewer's state as JSON.

``GET /state`` returns what the viewer shows (mode, step or sim time, the z the policy last
observed, λ, every scene node's pose as sent to the browser, connected clients); ``GET
/health`` answers ``ok``. Tests, the backend's launcher and curious users read it; viser's own
HTTP server has no hook for extra routes, hence a second port.
"""

from __future__ import annotations

import json
import math
import threading
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any


def _clean(value: Any) -> Any:
    """NaN/inf → None, so the body is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


def serve_state(get_state: Callable[[], dict[str, Any]], port: int = 0) -> ThreadingHTTPServer:
    """Start the endpoint in a daemon thread; ``server.server_address[1]`` is its port."""

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # http.server's naming
            if self.path.split("?")[0] == "/state":
                body = json.dumps(_clean(get_state())).encode()
                kind = "application/json"
            elif self.path == "/health":
                body, kind = b"ok", "text/plain"
            else:
                self.send_error(404, "try /state")
                return
            self.send_response(200)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: Any) -> None:  # quiet: one line per poll is noise
            pass

    server = ThreadingHTTPServer(("127.0.0.1", port), Handler)
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, name="viewer-state", daemon=True).start()
    return server
