"""The HTTP API under /api: one router per resource (backend/api/security.py guards them all)."""

from fastapi import APIRouter, Depends

from backend.api.bounds import no_nul_in_query
from backend.api.routes import (
    artifacts,
    events,
    experiments,
    export,
    health,
    jobs,
    metrics,
    rerun,
    runs,
    session,
    stream,
    sweeps,
    tasks,
    viewers,
)
from storage.protocol import API_PREFIX

# The token, Host and cross-site checks run before routing (backend/api/security.py).
api_router = APIRouter(prefix=API_PREFIX, dependencies=[Depends(no_nul_in_query)])
# export before runs: "/runs.csv" must not be read as a run id.
for module in (
    health,
    session,
    experiments,
    export,
    runs,
    metrics,
    rerun,
    events,
    artifacts,
    stream,
    jobs,
    sweeps,
    tasks,
    viewers,
):
    api_router.include_router(module.router)
