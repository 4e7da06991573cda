"""The dashboard's sign-in: /api/session (backend/api/security.py says what the cookie is).

GET says whether this server needs a token and whether the caller is signed in; POST with the
token starts a session and sets its cookie (for the browser session: no expiry date; the server
ends it after SESSION_LIFETIME_S), DELETE ends it on the server and removes the cookie. With no
token configured there is nothing to sign in to: GET says so, POST and DELETE do nothing.
"""

from __future__ import annotations

from fastapi import APIRouter, Request, Response
from fastapi.responses import JSONResponse
from starlette.requests import cookie_parser

from backend.api.schemas.session import SessionIn, SessionPublic
from backend.api.security import SESSION_PATH, Policy, session_cookie_name
from storage.protocol import API_PREFIX

router = APIRouter(tags=["session"])
PATH = SESSION_PATH.removeprefix(API_PREFIX)


def _policy(request: Request) -> Policy:
    return request.app.state.security


@router.get(PATH)
def session(request: Request) -> SessionPublic:
    """Whether requests need the token, and whether this one carries it (cookie or header)."""
    policy = _policy(request)
    if policy.token is None:
        return SessionPublic(required=False, signed_in=True)
    signed_in = policy.bearer_ok(request.headers) or policy.session_ok(request.headers)
    return SessionPublic(required=True, signed_in=signed_in)


@router.post(PATH, status_code=204, responses={401: {"description": "wrong token"}})
def sign_in(body: SessionIn, request: Request) -> Response:
    """Sign this browser in with the server's ANYCOST_API_TOKEN."""
    policy = _policy(request)
    if policy.token is None:
        return Response(status_code=204)
    if not policy.token_matches(body.token):
        return JSONResponse(
            {"detail": [{"loc": ["body", "token"], "msg": "wrong token", "type": "auth"}]},
            status_code=401,
        )
    response = Response(status_code=204)
    response.set_cookie(
        session_cookie_name(request.headers), policy.sessions.new(), httponly=True,
        samesite="strict", path="/", secure=request.url.scheme == "https",
    )  # fmt: skip
    return response


@router.delete(PATH, status_code=204)
def sign_out(request: Request) -> Response:
    """End this browser's session: the server forgets it, the browser drops the cookie."""
    name = session_cookie_name(request.headers)
    sid = cookie_parser(request.headers.get("cookie", "")).get(name)
    if sid:
        _policy(request).sessions.end(sid)
    response = Response(status_code=204)
    response.delete_cookie(name, path="/", httponly=True, samesite="strict")
    return response
