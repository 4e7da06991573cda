"""The FastAPI application: `create_app(settings)` wires the store, the live hub and the routers."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from backend.api import api_router, errors, security
from backend.api.frontend import mount_frontend
from backend.api.routes.health import VERSION
from backend.api.warmup import warm_routes
from backend.jobs.runtime import JobsRuntime
from backend.services.live import LiveHub
from backend.settings import Settings
from storage import Store


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new app over the store named by `settings` (the schema must already be migrated)."""
    settings = settings or Settings()
    store = Store(settings.database_url, settings.data_dir)
    hub = LiveHub(
        store,
        settings.stream_poll_interval,
        settings.stream_queue_size,
        settings.stream_queue_bytes,
    )
    jobs = JobsRuntime(settings, store)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        await hub.start()
        jobs.start()
        await warm_routes(app)
        try:
            yield
        finally:
            await jobs.stop()  # running local jobs checkpoint and are requeued to resume
            await hub.stop()
            store.close()

    app = FastAPI(
        title="anycost",
        version=VERSION,
        summary="Value-constrained RL lab: runs, metrics, artifacts and live streams",
        lifespan=lifespan,
    )
    app.state.settings, app.state.store, app.state.hub = settings, store, hub
    app.state.jobs = jobs
    errors.install(app)
    security.install(app, settings)
    app.include_router(api_router)
    mount_frontend(app, settings.frontend_dist)
    return app
