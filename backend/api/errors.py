"""Exception handlers: every error a user can cause becomes a 4xx that says what is wrong.

The store raises its own exceptions (storage.errors); this module is the one place that maps them
to HTTP statuses, so routes stay free of try/except. Anything unexpected becomes a plain 500 with
no traceback in the body (the traceback goes to the server log), answered by CatchAll so that the
keep-alive connection survives it.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import orjson
from fastapi import FastAPI, Request, status
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DataError, OperationalError
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from storage.errors import (
    BatchTooLarge,
    Conflict,
    FilesError,
    InvalidBatch,
    NotFound,
    StorageError,
    StorageFull,
    UnsafePath,
    storage_full_reason,
)
from storage.limits import unstorable
from storage.run_filter import InvalidFilter

log = logging.getLogger("anycost.api")


class BodyTooLarge(Exception):
    """A request body over the server's byte limit (413)."""

    def __init__(self, limit: int):
        super().__init__(f"request body larger than {limit} bytes (the server's limit)")
        self.limit = limit


def _detail(code: int, detail: object, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse({"detail": detail}, status_code=code, headers=headers)


def field_error(loc: list[str | int], msg: str, kind: str = "value_error") -> list[dict]:
    """A 422 detail in FastAPI's own shape, so clients parse one format for every 422."""
    return [{"type": kind, "loc": loc, "msg": msg}]


async def _not_found(_: Request, exc: Exception) -> JSONResponse:
    return _detail(status.HTTP_404_NOT_FOUND, str(exc))


async def _invalid_batch(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, InvalidBatch)
    loc: list[str | int] = ["body"]
    if exc.field:
        loc.append(exc.field)
    return _detail(status.HTTP_422_UNPROCESSABLE_CONTENT, field_error(loc, str(exc)))


async def _invalid_filter(_: Request, exc: Exception) -> JSONResponse:
    return _detail(
        status.HTTP_422_UNPROCESSABLE_CONTENT, field_error(["query", "filter"], str(exc))
    )


async def _too_large(_: Request, exc: Exception) -> JSONResponse:
    return _detail(status.HTTP_413_CONTENT_TOO_LARGE, str(exc))


async def _unsafe_path(_: Request, exc: Exception) -> JSONResponse:
    return _detail(status.HTTP_400_BAD_REQUEST, str(exc))


async def _conflict(_: Request, exc: Exception) -> JSONResponse:
    return _detail(status.HTTP_409_CONFLICT, str(exc))


async def _storage_error(_: Request, exc: Exception) -> JSONResponse:
    return _detail(status.HTTP_400_BAD_REQUEST, str(exc))


MAX_ECHOED_INPUT = 200
"""longest string input repeated back in a 422 (a 1 MB field is not sent back)"""


def _echoable(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)  # JSON has no NaN: echoing one made the 422 itself a 500
    if isinstance(value, str):  # a lone surrogate cannot be encoded in the answer either
        return len(value) <= MAX_ECHOED_INPUT and unstorable(value) is None
    return value is None or isinstance(value, (bool, int))


async def _validation_error(_: Request, exc: Exception) -> JSONResponse:
    """FastAPI's 422, but repeating only small scalar inputs: a deep or non-finite input cannot
    break the encoding of the answer that refuses it."""
    assert isinstance(exc, RequestValidationError)
    details = []
    for err in exc.errors():
        d = {k: v for k, v in err.items() if k not in ("input", "ctx", "url")}
        if err["type"] == "json_value":  # backend.api.bounds.json_bounds: the path inside the field
            d["loc"] = [*err["loc"], *err["ctx"]["where"]]
        if "input" in err and _echoable(err["input"]):
            d["input"] = err["input"]
        ctx = err.get("ctx")
        if isinstance(ctx, dict) and err["type"] != "json_value":
            d["ctx"] = {k: v for k, v in ctx.items() if _echoable(v)}
        details.append(jsonable_encoder(d))
    return _detail(status.HTTP_422_UNPROCESSABLE_CONTENT, details)


async def _storage_full(request: Request, exc: Exception) -> JSONResponse:
    # 507, not 503: a full or read-only disk does not clear by retrying in a second, so the
    # tracking client keeps its points locally instead of retrying forever.
    reason = str(exc) if isinstance(exc, StorageFull) else storage_full_reason(exc)
    log.error("storage full on %s %s: %s", request.method, request.url.path, exc)
    return _detail(507, f"insufficient storage: {reason}")


async def _files_error(request: Request, exc: Exception) -> JSONResponse:
    log.error("files error on %s %s: %s", request.method, request.url.path, exc)
    return _detail(status.HTTP_500_INTERNAL_SERVER_ERROR, str(exc))


async def _data_error(request: Request, exc: Exception) -> JSONResponse:
    # The schemas bound every stored value first; reaching this means one bound is missing.
    log.warning("value refused by the database on %s %s: %s", request.method, request.url.path, exc)
    msg = "a value does not fit its database column (too long, out of range or not storable)"
    return _detail(status.HTTP_422_UNPROCESSABLE_CONTENT, field_error(["body"], msg))


async def _database_busy(request: Request, exc: Exception) -> JSONResponse:
    # The store waits on SQLite's lock for a long busy_timeout; if even that runs out the client
    # should retry later, not see the driver's message.
    if storage_full_reason(exc) is not None:
        return await _storage_full(request, exc)
    log.warning("database error on %s %s: %s", request.method, request.url.path, exc)
    return _detail(
        status.HTTP_503_SERVICE_UNAVAILABLE,
        "the database is busy or unreachable; retry later",
        headers={"Retry-After": "1"},
    )


class CatchAll:
    """Answers an unhandled exception with a 500 and returns normally.

    Starlette's own last-resort handler sends the 500 and then re-raises, and uvicorn closes
    the connection on an exception: the client's next request on that keep-alive connection
    failed with ECONNRESET. An exception after the response has started cannot be answered
    any more; it still propagates (the connection must close, the body is incomplete).
    """

    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, receive, tracking_send)
        except Exception as exc:
            log.error("unhandled error on %s %s", scope["method"], scope["path"], exc_info=exc)
            if started:
                raise
            body = orjson.dumps({"detail": "internal server error"})
            await send({
                "type": "http.response.start", "status": 500,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())],
            })  # fmt: skip
            await send({"type": "http.response.body", "body": body})


def install(app: FastAPI) -> None:
    """Register the handlers (Starlette picks the most specific class of the raised error)."""
    app.add_exception_handler(NotFound, _not_found)
    app.add_exception_handler(BatchTooLarge, _too_large)
    app.add_exception_handler(BodyTooLarge, _too_large)
    app.add_exception_handler(InvalidBatch, _invalid_batch)
    app.add_exception_handler(InvalidFilter, _invalid_filter)
    app.add_exception_handler(UnsafePath, _unsafe_path)
    app.add_exception_handler(Conflict, _conflict)
    app.add_exception_handler(StorageFull, _storage_full)
    app.add_exception_handler(FilesError, _files_error)
    app.add_exception_handler(StorageError, _storage_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(OperationalError, _database_busy)
    app.add_exception_handler(DataError, _data_error)
    app.add_middleware(CatchAll)
