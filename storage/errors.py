"""Errors the store raises; the backend maps each to one HTTP status."""

import errno


class StorageError(Exception):
    """Base class of everything the store raises on purpose."""


class NotFound(StorageError):
    """An unknown run, experiment, artifact or job (HTTP 404)."""


class InvalidBatch(StorageError):
    """A metrics batch that cannot be stored; nothing of it was written (HTTP 422).

    `field` names the offending part of the batch, e.g. ``eval/reward.value[3]``.
    """

    def __init__(self, message: str, field: str | None = None):
        super().__init__(message)
        self.field = field


class InvalidField(InvalidBatch):
    """A field of a run the store refuses, e.g. an ended_at before started_at (HTTP 422 naming
    the field)."""


class BatchTooLarge(InvalidBatch):
    """A batch over MAX_BATCH_POINTS (HTTP 413)."""


class UnsafePath(StorageError):
    """An artifact path that would leave the run's directory (HTTP 400)."""


class Conflict(StorageError):
    """A state change that is not allowed, e.g. cancelling an ended job (HTTP 409)."""


class FilesError(StorageError):
    """A run's files could not be changed as asked (HTTP 500 with the reason)."""


class StorageFull(StorageError):
    """The disk (or the database) cannot take the write: full or read-only (HTTP 507).

    Retrying soon will not help, unlike a busy database: a client should keep its data locally.
    """


_FULL_ERRNOS = {errno.ENOSPC: "no space left on the device", errno.EROFS: "read-only file system"}
if hasattr(errno, "EDQUOT"):
    _FULL_ERRNOS[errno.EDQUOT] = "disk quota exceeded"
_FULL_SQLITE = ("database or disk is full", "attempt to write a readonly database")
_FULL_SQLSTATES = {
    "53100": "the database server's disk is full",
    "25006": "the database is read-only",
}


def storage_full_reason(exc: BaseException) -> str | None:
    """Why `exc` means the storage cannot take writes (disk full, read-only), or None.

    Knows OSError errnos, SQLite's messages and PostgreSQL's SQLSTATEs (DiskFull, read-only
    transaction); SQLAlchemy's wrappers are looked through (`.orig`).
    """
    orig = getattr(exc, "orig", None) or exc
    if isinstance(orig, OSError) and orig.errno in _FULL_ERRNOS:
        return _FULL_ERRNOS[orig.errno]
    state = getattr(orig, "sqlstate", None)
    if state in _FULL_SQLSTATES:
        return _FULL_SQLSTATES[state]
    text = str(orig)
    for message in _FULL_SQLITE:
        if message in text:
            return f"the database reports: {message}"
    return None
