"""The dashboard's sign-in (backend/api/routes/session.py)."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict

from backend.api.bounds import text_bounds


class SessionIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    token: Annotated[str, text_bounds(min_length=1)]
    """the server's ANYCOST_API_TOKEN"""


class SessionPublic(BaseModel):
    required: bool
    """whether requests under /api need the token (ANYCOST_API_TOKEN is set)"""
    signed_in: bool
    """whether this request carried it (the session cookie or a bearer header)"""
