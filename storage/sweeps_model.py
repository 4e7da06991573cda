"""The `sweeps` table: one row per sweep (a grid or a named preset expanded into jobs).

Kept beside storage/models.py rather than in it so that the jobs work did not edit the shared
schema module; it registers on the same `Base.metadata`, so Alembic sees it as long as this
module is imported (backend.jobs imports it; the lead may move the class into models.py).
Jobs point at their sweep through `jobs.sweep_id`.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ForeignKey, String
from sqlalchemy.orm import Mapped, mapped_column

from storage.models import PK, TIMESTAMP, Base, utcnow


class Sweep(Base):
    __tablename__ = "sweeps"
    id: Mapped[int] = mapped_column(PK, primary_key=True)
    name: Mapped[str | None] = mapped_column(String(200))
    experiment_id: Mapped[int | None] = mapped_column(
        ForeignKey("experiments.id", ondelete="SET NULL")
    )
    preset: Mapped[str | None] = mapped_column(String(50))
    base_config: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    grid: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    dropped: Mapped[int] = mapped_column(
        default=0
    )  # combinations dropped as inapplicable/duplicate
    created_at: Mapped[datetime] = mapped_column(TIMESTAMP, default=utcnow)
