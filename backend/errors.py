"""Exception handlers: every error a user can cause becomes a 4xx that says what is wrong.

The store raises its own exceptions (storage.errors); this module is the one place that maps them
to HTTP statuses, so routes stay free of try/except. Anything unexpected becomes a plain 500 with
no traceback in the body (the traceback goes to the server log).
"""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request, status
from fastapi.responses import JSONResponse
from sqlalchemy.exc import OperationalError

from storage.errors import BatchTooLarge, Conflict, InvalidBatch, NotFound, StorageError, UnsafePath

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
    loc: list[str | int] = ["body"] + ([exc.field] if exc.field else [])
    return _detail(status.HTTP_422_UNPROCESSABLE_CONTENT, field_error(loc, str(exc)))


async def _too_large(_: Request, exc: Exception) -> JSONResponse:
    return _detail(status.HTTP_413_CONTENT_TOO_LARGE, str(exc))


async def _unsafe_path(_: Request, exc: Exception) -> JSONResponse:
    return _detail(status.HTTP_400_BAD_REQUEST, str(exc))


async def _conflict(_: Request, exc: Exception) -> JSONResponse:
    return _detail(status.HTTP_409_CONFLICT, str(exc))


async def _storage_error(_: Request, exc: Exception) -> JSONResponse:
    return _detail(status.HTTP_400_BAD_REQUEST, str(exc))


async def _database_busy(request: Request, exc: Exception) -> JSONResponse:
    # The store waits on SQLite's lock for a long busy_timeout; if even that runs out the client
    # should retry later, not see the driver's message.
    log.warning("database error on %s %s: %s", request.method, request.url.path, exc)
    return _detail(
        status.HTTP_503_SERVICE_UNAVAILABLE,
        "the database is busy or unreachable; retry later",
        headers={"Retry-After": "1"},
    )


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.error("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
    return _detail(status.HTTP_500_INTERNAL_SERVER_ERROR, "internal server error")


def install(app: FastAPI) -> None:
    """Register the handlers (Starlette picks the most specific class of the raised error)."""
    app.add_exception_handler(NotFound, _not_found)
    app.add_exception_handler(BatchTooLarge, _too_large)
    app.add_exception_handler(BodyTooLarge, _too_large)
    app.add_exception_handler(InvalidBatch, _invalid_batch)
    app.add_exception_handler(UnsafePath, _unsafe_path)
    app.add_exception_handler(Conflict, _conflict)
    app.add_exception_handler(StorageError, _storage_error)
    app.add_exception_handler(OperationalError, _database_busy)
    app.add_exception_handler(Exception, _unexpected)
