"""Dependencies shared by the routes, as types (`store: StoreDep`).

Access control (Host, cross-site writes, the bearer token) is backend/api/security.py's middleware.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from backend.services.live import LiveHub
from backend.settings import Settings
from storage import Store


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_store(request: Request) -> Store:
    return request.app.state.store


def get_hub(request: Request) -> LiveHub:
    return request.app.state.hub


SettingsDep = Annotated[Settings, Depends(get_settings)]
StoreDep = Annotated[Store, Depends(get_store)]
HubDep = Annotated[LiveHub, Depends(get_hub)]
