"""Times in UTC: how every table stores them, and what a naive datetime is taken to be."""

from __future__ import annotations

from datetime import UTC, datetime


def as_utc(t: datetime) -> datetime:
    """``t`` as an aware datetime in UTC; a naive one (SQLite hands them back so, callers may
    pass them) is read as UTC."""
    return t.astimezone(UTC) if t.tzinfo else t.replace(tzinfo=UTC)
