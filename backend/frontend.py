"""Serving the built dashboard (frontend/dist) at "/", with the SPA fallback to index.html."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI, HTTPException, Request
from fastapi.responses import FileResponse, HTMLResponse, Response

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
            target = (dist / path).resolve()
            if target.is_relative_to(dist) and target.is_file():
                return FileResponse(target)
        # Client-side routes (/runs/3, /compare …) all load the single page.
        return FileResponse(index, headers={"Cache-Control": "no-cache"})
