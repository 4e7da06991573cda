"""anycost's storage: the only code that knows the schema (runs, metrics, artifacts, events, jobs,
sweeps).

Free of torch and FastAPI: the trainer writes through it directly (sqlite:// or postgresql:// URIs)
and the backend serves it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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

_EXPORTS = {
    "ENDED": "storage.store",
    "RUN_STATUSES": "storage.store",
    "Store": "storage.store",
    "MAX_BATCH_POINTS": "storage.series",
    "BatchTooLarge": "storage.errors",
    "Conflict": "storage.errors",
    "InvalidBatch": "storage.errors",
    "NotFound": "storage.errors",
    "StorageError": "storage.errors",
    "UnsafePath": "storage.errors",
}
"""Loaded on first use (PEP 562), not when the package is: a trainer's usage error, the
torch-free config the backend validates jobs with and the command-line parser import
storage.cli or storage.limits, and must not pay for SQLAlchemy and the ORM models to do so."""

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


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'storage' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once: later lookups do not come back here
    return value
