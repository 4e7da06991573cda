"""GET /api/health: is the server up, which version, which database."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from fastapi import APIRouter

from backend.api.deps import StoreDep
from backend.api.schemas.health import Health

router = APIRouter(tags=["health"])


def _version() -> str:
    try:
        return version("anycost")
    except PackageNotFoundError:  # running from a source tree that was never installed
        return "0+unknown"


VERSION = _version()


@router.get("/health")
def health(store: StoreDep) -> Health:
    """Liveness and the kind of database behind the store."""
    return Health(status="ok", version=VERSION, database=store.dialect)
