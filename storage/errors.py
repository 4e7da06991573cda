"""Errors the store raises; the backend maps each to one HTTP status."""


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


class BatchTooLarge(InvalidBatch):
    """A batch over MAX_BATCH_POINTS (HTTP 413)."""


class UnsafePath(StorageError):
    """An artifact path that would leave the run's directory (HTTP 400)."""


class Conflict(StorageError):
    """A state change that is not allowed, e.g. cancelling an ended job (HTTP 409)."""
