"""Who may talk to the server: Host allow-list, cross-site write refusal, bearer token.

One ASGI middleware checks every request before any route sees it, in this order:

1. **Host** (DNS rebinding): the ``Host`` header must name this server: a loopback name
   (``localhost``, ``127.0.0.1``, ``[::1]``), the specific address it binds (``ANYCOST_HOST``), or
   one of ``ANYCOST_ALLOWED_HOSTS`` (``*`` allows any). Otherwise 400.
2. **Cross-site writes** (CSRF): a POST/PUT/PATCH/DELETE must be one a browser would only send
   after a CORS preflight, which this server never grants: ``Content-Type: application/json``, or
   the ``X-Anycost-Client`` header (multipart uploads, bodyless actions). An ``Origin`` header, when
   present, must be this server's own (or one of ``ANYCOST_ALLOWED_ORIGINS``). Otherwise 403.
3. **Token**: with ``ANYCOST_API_TOKEN`` set, ``Authorization: Bearer <token>`` is needed for every
   write under /api, and with ``ANYCOST_AUTH=all`` (the default when a token is set) for every
   read under /api too; ``/api/health``, ``/api/session``, the dashboard's files and the API docs
   stay open. Otherwise 401. The dashboard signs in once (``POST /api/session`` with the token)
   and then sends a session cookie instead (``Sessions``): a random id this server process
   keeps (signing out forgets it; a restart forgets them all), HttpOnly and SameSite=Strict, so
   every request a page makes carries it (fetch, the live EventSource, file and CSV links), no
   script can read it and no other site's page can send it; named by the port, so two servers
   on one host keep their own.

``install`` also rewrites the OpenAPI document's ``security`` from the same ``needs_token``
predicate, so the schema declares exactly what is enforced.
"""

from __future__ import annotations

import hmac
import secrets
import threading
import time
from collections.abc import Awaitable, Callable, MutableMapping
from dataclasses import dataclass, field
from typing import Any, Literal
from urllib.parse import urlsplit

from fastapi import FastAPI
from starlette.datastructures import Headers
from starlette.requests import cookie_parser
from starlette.responses import JSONResponse

from backend.settings import Settings
from storage.protocol import CLIENT_HEADER

WRITE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
LOOPBACK_HOSTS = frozenset({"localhost", "127.0.0.1", "::1"})
SESSION_PATH = "/api/session"
SESSION_COOKIE = "anycost_session"
OPEN_PATHS = frozenset({"/api/health", SESSION_PATH})
_ANY_ADDRESS = frozenset({"", "0.0.0.0", "::", "[::]"})
_DEFAULT_PORTS = {"http": "80", "https": "443"}
BEARER = "bearerAuth"

SESSION_LIFETIME_S = 7 * 24 * 3600.0
"""how long a sign-in lasts at most, browser open or not (a copied cookie stops working then)"""

Scope = MutableMapping[str, Any]


class Sessions:
    """The signed-in browsers of this server process: random ids, each with its expiry."""

    def __init__(self, lifetime_s: float = SESSION_LIFETIME_S) -> None:
        self.lifetime_s = lifetime_s
        self._expiry: dict[str, float] = {}
        self._lock = threading.Lock()

    def new(self) -> str:
        sid = secrets.token_urlsafe(32)
        with self._lock:
            now = time.monotonic()
            self._expiry = {k: t for k, t in self._expiry.items() if t > now}  # drop stale ones
            self._expiry[sid] = now + self.lifetime_s
        return sid

    def valid(self, sid: str) -> bool:
        with self._lock:
            expiry = self._expiry.get(sid)
        return expiry is not None and expiry > time.monotonic()

    def end(self, sid: str) -> None:
        with self._lock:
            self._expiry.pop(sid, None)


def session_cookie_name(headers: Headers) -> str:
    """`anycost_session_<port>`: cookies are per host, not per port, so two servers on one
    machine would otherwise overwrite each other's sign-in."""
    host = headers.get("host", "")
    port = host.rsplit(":", 1)[1] if ":" in host.rsplit("]", 1)[-1] else ""
    return f"{SESSION_COOKIE}_{port or 'default'}"


ASGIApp = Callable[[Scope, Callable, Callable], Awaitable[None]]


def _host_name(netloc: str) -> str:
    """'Example.org:8000' → 'example.org', '[::1]:8000' → '::1' (lower case, no trailing dot)."""
    netloc = netloc.strip().lower()
    if netloc.startswith("["):
        return netloc[1 : netloc.find("]")] if "]" in netloc else netloc
    return netloc.rsplit(":", 1)[0].rstrip(".") if netloc.count(":") == 1 else netloc.rstrip(".")


def _names(text: str) -> frozenset[str]:
    return frozenset(n for n in (_host_name(p) for p in text.split(",")) if n)


def _netloc(scheme: str, netloc: str) -> str:
    """A host[:port] in one spelling, the scheme's default port dropped."""
    netloc = netloc.strip().lower()
    default = _DEFAULT_PORTS.get(scheme)
    if default and netloc.endswith(":" + default):
        netloc = netloc[: -len(default) - 1]
    return netloc


@dataclass(frozen=True)
class Policy:
    """What the middleware enforces, derived once from the settings."""

    hosts: frozenset[str]
    """Host names answered to ("*": any)"""
    origins: frozenset[str]
    """other origins (scheme://host[:port]) whose pages may write"""
    token: str | None
    auth: Literal["writes", "all"]
    """which requests under /api need the token (when one is set)"""
    sessions: Sessions = field(default_factory=lambda: Sessions())
    """the dashboard's signed-in browsers"""

    @classmethod
    def of(cls, settings: Settings) -> Policy:
        hosts = set(LOOPBACK_HOSTS) | _names(settings.allowed_hosts)
        if settings.host.strip().lower() not in _ANY_ADDRESS:
            hosts.add(_host_name(settings.host))
        origins = frozenset(
            o.strip().lower().rstrip("/") for o in settings.allowed_origins.split(",") if o.strip()
        )
        assert settings.auth is not None  # Settings' validator picks it from the token
        return cls(frozenset(hosts), origins, settings.api_token, settings.auth, Sessions())

    def needs_token(self, method: str, path: str) -> bool:
        """Does `method path` need the bearer token? (Also what the OpenAPI declares.)"""
        if self.token is None or method == "OPTIONS" or path in OPEN_PATHS:
            return False  # OPTIONS: a CORS preflight never carries credentials
        if not path.startswith("/api/"):
            return False  # the dashboard's files and /docs hold no data
        return method in WRITE_METHODS or self.auth == "all"

    # --- the three checks: None (pass) or (status, message) --------------------------------
    def host_refusal(self, headers: Headers) -> str | None:
        if "*" in self.hosts:
            return None
        given = headers.get("host", "")
        if _host_name(given) in self.hosts:
            return None
        return (
            f"Host {given!r} is not a name this server answers to; add it to "
            "ANYCOST_ALLOWED_HOSTS (comma-separated) if it is"
        )

    def cross_site_refusal(self, method: str, headers: Headers) -> str | None:
        if method not in WRITE_METHODS:
            return None
        origin = headers.get("origin")
        if origin is not None and not self._own_origin(origin, headers.get("host", "")):
            return (
                f"cross-site request refused: Origin {origin!r} is not this server; add it to "
                "ANYCOST_ALLOWED_ORIGINS if its pages may write here"
            )
        media = headers.get("content-type", "").split(";", 1)[0].strip().lower()
        if media == "application/json" or media.endswith("+json") or headers.get(CLIENT_HEADER):
            return None
        return (
            "cross-site request refused: a write needs Content-Type: application/json or an "
            f"{CLIENT_HEADER} header (any value; multipart uploads and bodyless actions send it)"
        )

    # --- the dashboard's session cookie ------------------------------------------------------
    def session_ok(self, headers: Headers) -> bool:
        """The request carries a live session of this server."""
        if self.token is None:
            return False
        # Starlette's parser, not http.cookies: that one stops at the first cookie it cannot
        # read, and other apps on localhost share the jar (a JSON-valued cookie is enough).
        given = cookie_parser(headers.get("cookie", "")).get(session_cookie_name(headers))
        return given is not None and self.sessions.valid(given)

    def bearer_ok(self, headers: Headers) -> bool:
        scheme, _, given = headers.get("authorization", "").partition(" ")
        return scheme.lower() == "bearer" and self.token_matches(given)

    def token_matches(self, given: str) -> bool:
        return self.token is not None and hmac.compare_digest(given.encode(), self.token.encode())

    def _own_origin(self, origin: str, host: str) -> bool:
        origin = origin.strip().lower().rstrip("/")
        if origin in self.origins:
            return True
        parts = urlsplit(origin)
        if parts.scheme not in _DEFAULT_PORTS or not parts.netloc:
            return False  # "null" (sandboxed frames, file://) and other schemes
        return _netloc(parts.scheme, parts.netloc) == _netloc(parts.scheme, host)

    def token_refusal(self, method: str, path: str, headers: Headers) -> str | None:
        if not self.needs_token(method, path):
            return None
        assert self.token is not None
        # Constant-time comparison: the token is the only thing guarding the API.
        if self.bearer_ok(headers) or self.session_ok(headers):
            return None
        given = headers.get("authorization", "").partition(" ")[2]
        what = "missing bearer token" if not given else "wrong bearer token"
        scope = "writes" if self.auth == "writes" else "requests under /api"
        return f"{what}: {scope} need 'Authorization: Bearer <ANYCOST_API_TOKEN>'"


class SecurityMiddleware:
    """The checks of `Policy`, ahead of routing (pure ASGI: streams pass through untouched)."""

    def __init__(self, app: ASGIApp, policy: Policy) -> None:
        self.app, self.policy = app, policy

    async def __call__(self, scope: Scope, receive: Callable, send: Callable) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        p, headers = self.policy, Headers(scope=scope)
        method, path = scope["method"].upper(), scope["path"]
        response = None
        if msg := p.host_refusal(headers):
            response = JSONResponse({"detail": msg}, status_code=400)
        elif msg := p.cross_site_refusal(method, headers):
            response = JSONResponse({"detail": msg}, status_code=403)
        elif msg := p.token_refusal(method, path, headers):
            response = JSONResponse(
                {"detail": msg}, status_code=401, headers={"WWW-Authenticate": "Bearer"}
            )
        if response is not None:
            await response(scope, receive, send)
            return
        await self.app(scope, receive, send)


def _declare_security(schema: dict[str, Any], policy: Policy) -> None:
    """Each operation's `security` and error responses, from the policy that enforces them."""
    if policy.token is not None:
        schemes = schema.setdefault("components", {}).setdefault("securitySchemes", {})
        schemes[BEARER] = {
            "type": "http", "scheme": "bearer",
            "description": f"ANYCOST_API_TOKEN (ANYCOST_AUTH={policy.auth})",
        }  # fmt: skip
    for path, ops in schema.get("paths", {}).items():
        for method, op in ops.items():
            if not isinstance(op, dict) or method.upper() not in WRITE_METHODS | {"GET", "HEAD"}:
                continue
            responses = op.setdefault("responses", {})
            responses.setdefault("400", {"description": "Host header not allowed"})
            if method.upper() in WRITE_METHODS:
                responses.setdefault("403", {"description": "cross-site write refused"})
            if policy.needs_token(method.upper(), path):
                op["security"] = [{BEARER: []}]
                responses.setdefault("401", {"description": "missing or wrong bearer token"})
            else:
                op.pop("security", None)


def install(app: FastAPI, settings: Settings) -> None:
    """Add the middleware and make /openapi.json declare what it enforces."""
    policy = Policy.of(settings)
    app.state.security = policy  # the session route signs browsers in against it
    app.add_middleware(SecurityMiddleware, policy=policy)
    build = app.openapi

    def openapi() -> dict[str, Any]:
        schema = app.openapi_schema
        if schema is None:
            schema = build()  # build() caches the schema on the app: declared once
            _declare_security(schema, policy)
        return schema

    app.openapi = openapi  # type: ignore[method-assign]
