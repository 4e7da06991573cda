"""Route warm-up at start: the first browser request should not pay for building the API.

FastAPI (0.16x) builds each route's dependency model lazily, when its router is first matched,
and a request that reaches the dashboard's catch-all route walks every router: the first page
load after a start waited ~250 ms for it on this machine (measured by bench/dashboard.py's cold
render). One in-process request to "/" at start-up does that walk before anyone is waiting.
"""

from __future__ import annotations

import httpx
from fastapi import FastAPI


async def warm_routes(app: FastAPI) -> None:
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport, base_url="http://anycost.warmup") as client:
        await client.get("/")
