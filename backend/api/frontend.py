"""Serving the built dashboard (frontend/dist) at "/", with the SPA fallback to index.html."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI, HTTPException, Request
from fastapi.responses import FileResponse, HTMLResponse, Response

MAX_STATIC_PATH = 1024
"""longest path looked up in the build output (its files have short names)"""

NOT_BUILT = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>anycost</title></head>
<body style="font-family: system-ui, sans-serif; max-width: 40rem; margin: 4rem auto">
<h1>anycost</h1>
<p>The dashboard is not built yet (no <code>frontend/dist</code>). Build it with
<code>cd frontend &amp;&amp; npm ci &amp;&amp; npm run build</code>, or use the API directly:
<a href="/docs">/docs</a>.</p>
</body></html>
"""


def mount_frontend(app: FastAPI, dist: Path) -> None:
    """Register the catch-all GET route last, after the API and /docs."""
    dist = dist.resolve()

    @app.get("/{path:path}", include_in_schema=False)
    def frontend(path: str, request: Request) -> Response:
        if path == "api" or path.startswith("api/"):
            raise HTTPException(404, f"no API route {request.url.path}")
        index = dist / "index.html"
        if not index.is_file():
            # Looked up per request: building the dashboard needs no server restart.
            return HTMLResponse(NOT_BUILT)
        if path:
            target = _static_file(dist, path)
            if target is not None:
                return FileResponse(target)
        # Client-side routes (/runs/3, /compare …) all load the single page.
        return FileResponse(index, headers={"Cache-Control": "no-cache"})


def _static_file(dist: Path, path: str) -> Path | None:
    """The built file `path` names inside `dist`, or None (then the single page answers).

    A path no file can have (a NUL, a name past the file system's limits) is simply not a file:
    without this check the OS's ValueError or ENAMETOOLONG became a 500.
    """
    if "\x00" in path or len(path) > MAX_STATIC_PATH:
        return None
    try:
        target = (dist / path).resolve()
        return target if target.is_relative_to(dist) and target.is_file() else None
    except (OSError, ValueError):
        return None
