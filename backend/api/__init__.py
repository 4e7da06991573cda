"""The HTTP API under /api: one router per resource, every write behind the token check."""

from fastapi import APIRouter, Depends

from backend.api.routes import (
    artifacts,
    events,
    experiments,
    export,
    health,
    jobs,
    metrics,
    runs,
    stream,
    sweeps,
    tasks,
)
from backend.deps import require_write_token

api_router = APIRouter(prefix="/api", dependencies=[Depends(require_write_token)])
# export before runs: "/runs.csv" must not be read as a run id.
for module in (
    health,
    experiments,
    export,
    runs,
    metrics,
    events,
    artifacts,
    stream,
    jobs,
    sweeps,
    tasks,
):
    api_router.include_router(module.router)
