"""Dependencies shared by the routes, as types (`store: StoreDep`), plus the write-token check."""

from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from backend.live import LiveHub
from backend.settings import Settings
from storage import Store

WRITE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_store(request: Request) -> Store:
    return request.app.state.store


def get_hub(request: Request) -> LiveHub:
    return request.app.state.hub


SettingsDep = Annotated[Settings, Depends(get_settings)]
StoreDep = Annotated[Store, Depends(get_store)]
HubDep = Annotated[LiveHub, Depends(get_hub)]

# auto_error=False: reads stay open, so a missing header is not an error by itself.
_bearer = HTTPBearer(auto_error=False, description="ANYCOST_API_TOKEN, needed for writes when set")


def require_write_token(
    request: Request,
    settings: SettingsDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """401 for a write without the right bearer token, when the server has ANYCOST_API_TOKEN set."""
    token = settings.api_token
    if token is None or request.method not in WRITE_METHODS:
        return
    given = credentials.credentials if credentials is not None else ""
    # Constant-time comparison: the token is the only thing guarding writes.
    if not hmac.compare_digest(given.encode(), token.encode()):
        detail = "missing bearer token" if credentials is None else "wrong bearer token"
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            detail=f"{detail}: writes need 'Authorization: Bearer <ANYCOST_API_TOKEN>'",
            headers={"WWW-Authenticate": "Bearer"},
        )
