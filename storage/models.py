"""The schema: the only module that knows table and column names (SQLAlchemy 2 declarative models).

Metrics are stored as append-only *chunks*: one row holds the points that one batch wrote for one
key, as packed little-endian arrays (int64 steps, float64 values and wall times). A point is still
(run, key, step, value, wall_time); packing them keeps a 1,000,000-point series readable in a few
milliseconds, keeps NaN and ±inf exact (SQLite turns a NaN REAL into NULL), and makes a batch of
10,000 points one INSERT per key. `latest_metrics` keeps one summary row per (run, key).
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.engine import Dialect
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship


def utcnow() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    type_annotation_map = {dict[str, Any]: JSON, list[Any]: JSON}


# BigInteger primary keys autoincrement on PostgreSQL but not on SQLite; this variant works on both.
PK = BigInteger().with_variant(Integer, "sqlite")


class UTCDateTime(TypeDecorator):
    """Timezone-aware UTC datetimes on every database (SQLite hands back naive ones)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        return value.replace(tzinfo=UTC) if value is not None and value.tzinfo is None else value


TIMESTAMP = UTCDateTime()


class Experiment(Base):
    __tablename__ = "experiments"
    id: Mapped[int] = mapped_column(PK, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    description: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(TIMESTAMP, default=utcnow)


# sqlite_autoincrement on every table whose ids name files or are followed by a cursor or a
# link: without it SQLite gives a deleted row's id to the next row (migrations 0003, 0004).
AUTOINCREMENT = {"sqlite_autoincrement": True}


class Run(Base):
    __tablename__ = "runs"
    __table_args__ = AUTOINCREMENT  # runs/<id>/ names the run's files
    id: Mapped[int] = mapped_column(PK, primary_key=True)
    experiment_id: Mapped[int] = mapped_column(ForeignKey("experiments.id", ondelete="CASCADE"))
    name: Mapped[str | None] = mapped_column(String(200))
    status: Mapped[str] = mapped_column(String(20), default="queued", index=True)
    config: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    tags: Mapped[list[Any]] = mapped_column(JSON, default=list)
    notes: Mapped[str | None] = mapped_column(Text)
    seed: Mapped[int | None] = mapped_column(Integer)
    task: Mapped[str | None] = mapped_column(String(100), index=True)
    method: Mapped[str | None] = mapped_column(String(100), index=True)
    created_at: Mapped[datetime] = mapped_column(TIMESTAMP, default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(TIMESTAMP)
    ended_at: Mapped[datetime | None] = mapped_column(TIMESTAMP)
    updated_at: Mapped[datetime] = mapped_column(TIMESTAMP, default=utcnow, onupdate=utcnow)
    archived_at: Mapped[datetime | None] = mapped_column(TIMESTAMP)  # hidden from lists when set

    experiment: Mapped[Experiment] = relationship()


class Param(Base):
    """The run's config flattened to dotted keys, for filtering (`param.alpha=0.001`)."""

    __tablename__ = "params"
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    key: Mapped[str] = mapped_column(String(250), primary_key=True)
    value: Mapped[str | None] = mapped_column(Text)
    num: Mapped[float | None] = mapped_column(Float)  # the value as a number, when it is one
    __table_args__ = (
        Index("ix_params_key_value", "key", "value"),
        Index("ix_params_key_num", "key", "num"),  # `params.alpha < 0.01` (storage/run_filter.py)
    )


class MetricChunk(Base):
    """Append-only points of one key of one run, as written by one batch."""

    __tablename__ = "metrics"
    id: Mapped[int] = mapped_column(PK, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"))
    key: Mapped[str] = mapped_column(String(250))
    count: Mapped[int] = mapped_column(Integer)
    step_min: Mapped[int] = mapped_column(BigInteger)
    step_max: Mapped[int] = mapped_column(BigInteger)
    steps: Mapped[bytes] = mapped_column(LargeBinary)  # int64 little-endian
    values: Mapped[bytes] = mapped_column(LargeBinary)  # float64 little-endian, NaN/±inf exact
    wall_times: Mapped[bytes] = mapped_column(LargeBinary)  # float64 seconds since the epoch
    __table_args__ = (
        Index("ix_metrics_run_key_step", "run_id", "key", "step_max"),
        AUTOINCREMENT,  # ids never reused: the live stream's cursor
    )


class MetricBatch(Base):
    """Batch ids already stored, so that a client's retry of a committed batch is a no-op."""

    __tablename__ = "metric_batches"
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    batch_id: Mapped[str] = mapped_column(String(64), primary_key=True)
    points: Mapped[int] = mapped_column(Integer)
    created_at: Mapped[datetime] = mapped_column(TIMESTAMP, default=utcnow)


class LatestMetric(Base):
    __tablename__ = "latest_metrics"
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    key: Mapped[str] = mapped_column(String(250), primary_key=True)
    step: Mapped[int] = mapped_column(BigInteger)
    value: Mapped[float | None] = mapped_column(Float)  # NULL stands for a non-finite latest value
    value_text: Mapped[str | None] = mapped_column(String(8))  # "nan" / "inf" / "-inf" when so
    wall_time: Mapped[float] = mapped_column(Float)
    min_value: Mapped[float | None] = mapped_column(Float)  # over finite values
    max_value: Mapped[float | None] = mapped_column(Float)
    count: Mapped[int] = mapped_column(BigInteger)


class Artifact(Base):
    __tablename__ = "artifacts"
    id: Mapped[int] = mapped_column(PK, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), index=True)
    kind: Mapped[str] = mapped_column(String(50))
    path: Mapped[str] = mapped_column(String(1000))  # relative to the run's directory
    step: Mapped[int | None] = mapped_column(BigInteger)
    meta: Mapped[dict[str, Any]] = mapped_column("metadata", JSON, default=dict)
    size: Mapped[int] = mapped_column(BigInteger, default=0)
    created_at: Mapped[datetime] = mapped_column(TIMESTAMP, default=utcnow)
    __table_args__ = (
        UniqueConstraint("run_id", "path", name="uq_artifacts_run_path"),
        AUTOINCREMENT,
    )


class Event(Base):
    """Run events: status changes, new artifacts, evaluations, errors, notes."""

    __tablename__ = "events"
    __table_args__ = AUTOINCREMENT  # the live stream's cursor
    id: Mapped[int] = mapped_column(PK, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), index=True)
    step: Mapped[int | None] = mapped_column(BigInteger)
    kind: Mapped[str] = mapped_column(String(50))
    payload: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    created_at: Mapped[datetime] = mapped_column(TIMESTAMP, default=utcnow)


class Job(Base):
    """The scheduler's queue: one row per training job (used by the jobs issue)."""

    __tablename__ = "jobs"
    id: Mapped[int] = mapped_column(PK, primary_key=True)
    run_id: Mapped[int | None] = mapped_column(ForeignKey("runs.id", ondelete="SET NULL"))
    experiment_id: Mapped[int | None] = mapped_column(
        ForeignKey("experiments.id", ondelete="SET NULL")
    )
    sweep_id: Mapped[int | None] = mapped_column(BigInteger, index=True)
    config: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    state: Mapped[str] = mapped_column(String(20), default="queued")
    priority: Mapped[int] = mapped_column(Integer, default=0)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    executor: Mapped[str | None] = mapped_column(String(20))
    external_id: Mapped[str | None] = mapped_column(String(200))  # e.g. a Ray submission id
    worker: Mapped[str | None] = mapped_column(String(200))  # host:pid of the claiming scheduler
    pid: Mapped[int | None] = mapped_column(Integer)
    heartbeat_at: Mapped[datetime | None] = mapped_column(TIMESTAMP)
    exit_code: Mapped[int | None] = mapped_column(Integer)
    error: Mapped[str | None] = mapped_column(Text)
    log_path: Mapped[str | None] = mapped_column(String(1000))
    created_at: Mapped[datetime] = mapped_column(TIMESTAMP, default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(TIMESTAMP)
    ended_at: Mapped[datetime | None] = mapped_column(TIMESTAMP)
    __table_args__ = (Index("ix_jobs_state_priority", "state", "priority", "id"), AUTOINCREMENT)


class Sweep(Base):
    """One sweep: a grid (or a named preset of the paper's tables) expanded into jobs."""

    __tablename__ = "sweeps"
    __table_args__ = AUTOINCREMENT  # its runs carry the tag sweep:<id>
    id: Mapped[int] = mapped_column(PK, primary_key=True)
    name: Mapped[str | None] = mapped_column(String(200))
    experiment_id: Mapped[int | None] = mapped_column(
        ForeignKey("experiments.id", ondelete="SET NULL")
    )
    preset: Mapped[str | None] = mapped_column(String(50))
    base_config: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    grid: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    dropped: Mapped[int] = mapped_column(default=0)  # combinations inapplicable or repeated
    created_at: Mapped[datetime] = mapped_column(TIMESTAMP, default=utcnow)
