"""anycost's storage: the only code that knows the schema (runs, metrics, artifacts, events, jobs,
sweeps).

Free of torch and FastAPI: the trainer writes through it directly (sqlite:// or postgresql:// URIs)
and the backend serves it.
"""

from storage.errors import (
    BatchTooLarge,
    Conflict,
    InvalidBatch,
    NotFound,
    StorageError,
    UnsafePath,
)
from storage.series import MAX_BATCH_POINTS
from storage.store import ENDED, RUN_STATUSES, Store

__all__ = [
    "ENDED",
    "MAX_BATCH_POINTS",
    "RUN_STATUSES",
    "BatchTooLarge",
    "Conflict",
    "InvalidBatch",
    "NotFound",
    "StorageError",
    "Store",
    "UnsafePath",
]
