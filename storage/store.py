"""The store facade: one object that owns the database and the artifact directory.

Everything the backend and the tracking client do to stored data goes through here; rows become
plain entities (storage.entities) at this boundary.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any, BinaryIO

from sqlalchemy import Connection, delete, func, or_, select
from sqlalchemy.exc import IntegrityError

from storage import entities, metrics, models
from storage.artifacts import ArtifactFiles
from storage.db import make_engine, make_sessionmaker, normalize_url
from storage.errors import Conflict, InvalidBatch, InvalidField, NotFound
from storage.models import utcnow
from storage.params import flatten, param_number, param_text
from storage.run_filter import has_tag
from storage.run_filter import where as filter_where
from storage.series import MAX_STEP, parse_points
from storage.series_cache import SeriesCache
from storage.utc import as_utc

# killed: a script's run stopped by SIGTERM or Ctrl-C (storage/client.py); a trainer's is cancelled
RUN_STATUSES = ("queued", "running", "succeeded", "failed", "cancelled", "killed")
ENDED = ("succeeded", "failed", "cancelled", "killed")
ARCHIVED_CHOICES = ("exclude", "include", "only")
ORDERABLE = {
    "created_at",
    "started_at",
    "ended_at",
    "name",
    "status",
    "task",
    "method",
    "seed",
    "id",
}


class Store:
    def __init__(self, database_url: str, data_dir: str | Path):
        self.url = normalize_url(database_url)
        self.engine = make_engine(self.url)
        self.write_engine = (
            make_engine(self.url, for_writes=True)
            if self.engine.dialect.name == "sqlite"
            else self.engine
        )
        self._read = make_sessionmaker(self.engine)
        self._write = make_sessionmaker(self.write_engine)
        self.files = ArtifactFiles(data_dir)
        self.series_cache = SeriesCache()
        self.data_dir = Path(data_dir)

    @property
    def dialect(self) -> str:
        return self.engine.dialect.name

    def close(self) -> None:
        self.engine.dispose()
        if self.write_engine is not self.engine:
            self.write_engine.dispose()

    # ---- experiments -------------------------------------------------------------------------
    def create_experiment(self, name: str, description: str | None = None) -> entities.Experiment:
        with self._write.begin() as s:
            if s.scalar(select(models.Experiment).where(models.Experiment.name == name)):
                raise Conflict(f"experiment {name!r} already exists")
            row = models.Experiment(name=name, description=description)
            s.add(row)
            s.flush()
            return entities.Experiment.of(row)

    def get_or_create_experiment(self, name: str) -> entities.Experiment:
        try:
            with self._write.begin() as s:
                return entities.Experiment.of(self._experiment_row(s, name))
        except IntegrityError:  # created by a concurrent writer (PostgreSQL) in the meantime
            with self._read() as s:
                row = s.scalar(select(models.Experiment).where(models.Experiment.name == name))
                return entities.Experiment.of(row)

    def _experiment_row(self, s, name: str) -> models.Experiment:
        row = s.scalar(select(models.Experiment).where(models.Experiment.name == name))
        if row is None:
            row = models.Experiment(name=name)
            s.add(row)
            s.flush()
        return row

    def list_experiments(self) -> list[entities.Experiment]:
        with self._read() as s:
            rows = s.scalars(select(models.Experiment).order_by(models.Experiment.id))
            return [entities.Experiment.of(r) for r in rows]

    def get_experiment(self, experiment_id: int) -> entities.Experiment:
        with self._read() as s:
            row = s.get(models.Experiment, experiment_id)
            if row is None:
                raise NotFound(f"experiment {experiment_id} not found")
            return entities.Experiment.of(row)

    # ---- runs --------------------------------------------------------------------------------
    def create_run(
        self,
        experiment: str | int = "default",
        name: str | None = None,
        config: Mapping[str, Any] | None = None,
        tags: Sequence[str] = (),
        notes: str | None = None,
        seed: int | None = None,
        task: str | None = None,
        method: str | None = None,
        status: str = "queued",
        started_at: datetime | None = None,
    ) -> entities.Run:
        """A new run; `started_at` (an import's original start) defaults to now for a run that
        is created running."""
        _check_status(status)
        config = dict(config or {})
        # resolved in its own transaction first: nesting it would wait on our own write lock
        experiment_id = (
            self.get_experiment(experiment).id
            if isinstance(experiment, int)
            else self.get_or_create_experiment(experiment).id
        )
        with self._write.begin() as s:
            row = models.Run(
                experiment_id=experiment_id,
                name=name,
                status=status,
                config=config,
                tags=list(tags),
                notes=notes,
                seed=seed,
                task=task,
                method=method,
                started_at=started_at or (utcnow() if status == "running" else None),
            )
            s.add(row)
            s.flush()
            if not name:
                row.name = f"run-{row.id}"
            s.add_all(_param_row(row.id, k, v) for k, v in flatten(config).items())
            s.flush()
            return entities.Run.of(row)

    def get_run(self, run_id: int) -> entities.Run:
        with self._read() as s:
            return entities.Run.of(_run_row(s, run_id))

    def list_runs(
        self,
        status: str | Sequence[str] | None = None,
        tag: str | None = None,
        task: str | None = None,
        method: str | None = None,
        experiment_id: int | None = None,
        params: Mapping[str, str] | None = None,
        search: str | None = None,
        run_ids: Sequence[int] | None = None,
        limit: int = 1000,
        offset: int = 0,
        order_by: str = "-created_at",
        filter: str | None = None,
        archived: str = "exclude",
    ) -> tuple[list[entities.Run], int]:
        """A page of runs and how many match. `filter` is the filter language
        (storage/run_filter.py; InvalidFilter names its error); `archived`: exclude (the
        default), include or only — asking for `run_ids` shows them archived or not."""
        R = models.Run
        q = select(R)
        if archived not in ARCHIVED_CHOICES:
            raise InvalidBatch(f"archived must be one of {', '.join(ARCHIVED_CHOICES)}", "archived")
        if archived == "only":
            q = q.where(R.archived_at.is_not(None))
        elif archived == "exclude" and run_ids is None:
            q = q.where(R.archived_at.is_(None))
        if filter:
            q = q.where(filter_where(filter, self.dialect))
        if tag:
            q = q.where(has_tag(tag, self.dialect))
        if status:
            q = q.where(R.status.in_([status] if isinstance(status, str) else list(status)))
        if task:
            q = q.where(R.task == task)
        if method:
            q = q.where(R.method == method)
        if experiment_id is not None:
            q = q.where(R.experiment_id == experiment_id)
        if run_ids is not None:
            q = q.where(R.id.in_(list(run_ids)))
        for k, v in (params or {}).items():
            p = select(models.Param.run_id).where(
                models.Param.key == k, models.Param.value == param_text(_num_or_text(v))
            )
            q = q.where(R.id.in_(p))
        if search:
            like = f"%{search.lower()}%"
            q = q.where(
                or_(
                    func.lower(R.name).like(like),
                    func.lower(R.task).like(like),
                    func.lower(R.method).like(like),
                    func.lower(R.notes).like(like),
                    R.id.in_(
                        select(models.Param.run_id).where(func.lower(models.Param.value).like(like))
                    ),
                )
            )
        desc = order_by.startswith("-")
        # Sorted and paged by the database: a page of 50 out of 10,000 runs reads 50 rows. Runs
        # without a value sort last either way, ties by id: the order is the same on SQLite and
        # PostgreSQL (whose own NULLS default differs).
        order = []
        for by in order_columns(order_by.lstrip("-+")):
            order += [by.is_(None).asc(), by.desc() if desc else by.asc()]
        q = q.order_by(*order, R.id.asc())
        with self._read() as s:
            total = s.scalar(select(func.count()).select_from(q.order_by(None).subquery()))
            page = list(s.scalars(q.offset(offset).limit(limit)))
            return [entities.Run.of(r) for r in page], int(total or 0)

    def run_facets(self) -> dict[str, list[str]]:
        """The distinct tasks and methods of the runs that are not archived (the Runs page's
        selects), read by the database rather than by loading every run."""
        R = models.Run
        out: dict[str, list[str]] = {}
        with self._read() as s:
            for name in ("task", "method"):
                col = getattr(R, name)
                q = select(col).where(col.is_not(None), R.archived_at.is_(None)).distinct()
                out[name] = sorted(s.scalars(q))
        return out

    def update_run(
        self,
        run_id: int,
        *,
        tags: Sequence[str] | None = None,
        notes: str | None = None,
        name: str | None = None,
        config: Mapping[str, Any] | None = None,
    ) -> entities.Run:
        with self._write.begin() as s:
            row = _run_row(s, run_id)
            if tags is not None:
                row.tags = list(tags)
            if notes is not None:
                row.notes = notes
            if name is not None:
                row.name = name
            if config is not None:
                row.config = dict(config)
            s.flush()
            return entities.Run.of(row)

    def set_archived(self, run_ids: Sequence[int], archived: bool) -> list[entities.Run]:
        """Archive (hide from lists) or restore runs, all or none (NotFound names a missing id)."""
        with self._write.begin() as s:
            rows = [_run_row(s, i) for i in run_ids]
            now = utcnow()
            for row in rows:
                if archived:
                    row.archived_at = row.archived_at or now
                else:
                    row.archived_at = None
            s.flush()
            return [entities.Run.of(r) for r in rows]

    def set_status(
        self, run_id: int, status: str, ended_at: datetime | None = None
    ) -> entities.Run:
        """Change the status; an ended one stamps ended_at: now, or `ended_at` (an import's
        original end, which needs an ended status and may not precede the run's start)."""
        _check_status(status)
        if ended_at is not None and status not in ENDED:
            raise InvalidField(f"ended_at needs an ended status ({', '.join(ENDED)})", "ended_at")
        with self._write.begin() as s:
            row = _run_row(s, run_id)
            started = row.started_at
            if ended_at is not None and started is not None and as_utc(ended_at) < as_utc(started):
                raise InvalidField("ended_at is before the run's started_at", "ended_at")
            if row.status != status:
                row.status = status
                if status == "running":
                    row.started_at = row.started_at or utcnow()
                    row.ended_at = None
                elif status in ENDED:
                    row.ended_at = ended_at or utcnow()
                s.add(models.Event(run_id=run_id, kind="status", payload={"status": status}))
            elif ended_at is not None:
                row.ended_at = ended_at
            s.flush()
            return entities.Run.of(row)

    def delete_run(self, run_id: int) -> None:
        """Delete the run's rows and its directory, or neither (FilesError, StorageFull, Conflict).

        A run whose job is still running is refused: its trainer would write the files again.
        """
        with self._read() as s:
            _run_row(s, run_id)
            job = s.scalar(
                select(models.Job.id).where(
                    models.Job.run_id == run_id, models.Job.state.in_(("running", "cancelling"))
                )
            )
        if job is not None:
            raise Conflict(f"run {run_id} has job {job} running; cancel it first")
        trash = self.files.detach_run(run_id)
        try:
            self._delete_rows(run_id)
        except BaseException:
            self.files.reattach_run(run_id, trash)
            raise
        self.series_cache.drop_run(run_id)
        self.files.remove(trash)

    def _delete_rows(self, run_id: int) -> None:
        with self._write.begin() as s:
            _run_row(s, run_id)
            # explicit deletes: PostgreSQL cascades by FK, and SQLite too with foreign_keys=ON,
            # but being explicit keeps a database opened without the pragma consistent
            for model in (
                models.MetricChunk,
                models.LatestMetric,
                models.MetricBatch,
                models.Param,
                models.Artifact,
                models.Event,
            ):
                s.execute(delete(model).where(model.run_id == run_id))
            s.execute(delete(models.Run).where(models.Run.id == run_id))

    def log_params(self, run_id: int, params: Mapping[str, Any]) -> None:
        flat = flatten(params)
        with self._write.begin() as s:
            _run_row(s, run_id)
            for k, v in flat.items():
                s.merge(_param_row(run_id, k, v))

    def get_params(self, run_id: int | Sequence[int]) -> dict:
        ids = [run_id] if isinstance(run_id, int) else list(run_id)
        with self._read() as s:
            if isinstance(run_id, int):
                _run_row(s, run_id)
            out: dict[int, dict[str, str]] = {i: {} for i in ids}
            for p in s.scalars(select(models.Param).where(models.Param.run_id.in_(ids))):
                out[p.run_id][p.key] = p.value
        return out[run_id] if isinstance(run_id, int) else out

    # ---- metrics -----------------------------------------------------------------------------
    def write_batch(self, run_id: int, points: Any, batch_id: str | None = None) -> int:
        """Validate, then store a whole batch in one transaction; InvalidBatch writes nothing."""
        batch = parse_points(points)
        with self.write_engine.begin() as conn:
            return metrics.write_batch(conn, run_id, batch, batch_id)

    def rewind_metrics(self, run_id: int, after_step: int) -> int:
        """Drop the run's metric points with step > `after_step`; returns how many went.

        A trainer resumed from its checkpoint at `after_step` calls this before it logs again,
        so an interval its killed predecessor had logged past the checkpoint is stored once.
        """
        if type(after_step) is not int or not -1 <= after_step <= MAX_STEP:
            raise InvalidBatch(f"after_step must be an integer from -1 to {MAX_STEP}", "after_step")
        with self.write_engine.begin() as conn:
            dropped, _ = metrics.rewind(conn, run_id, after_step)
        self.series_cache.drop_run(run_id)
        return dropped

    def read_series(self, run_ids, keys=None, x="step", after_step=None, max_points=1000):
        ids = [run_ids] if isinstance(run_ids, int) else list(run_ids)
        with self._snapshot() as conn:
            return metrics.read_series(
                conn, ids, keys, x, after_step, max_points, self.series_cache
            )

    def _snapshot(self) -> Connection:
        """A read connection whose statements all see one snapshot (SQLite's BEGIN already does;
        PostgreSQL's default READ COMMITTED would give each statement its own)."""
        conn = self.engine.connect()
        if self.dialect == "postgresql":
            conn = conn.execution_options(isolation_level="REPEATABLE READ")
        return conn

    def read_full(self, run_id: int, keys=None):
        with self.engine.connect() as conn:
            return metrics.read_full(conn, run_id, keys)

    def metric_summary(
        self, run_id: int | Sequence[int], keys: Sequence[str] | None = None
    ) -> dict:
        """Latest value, step, min, max and count per metric key (only ``keys`` when given)."""
        ids = [run_id] if isinstance(run_id, int) else list(run_id)
        with self.engine.connect() as conn:
            out = metrics.summary(conn, ids, keys)
        return out[run_id] if isinstance(run_id, int) else out

    def metric_keys_and_last_steps(
        self, run_ids: Sequence[int]
    ) -> tuple[list[str], dict[int, int]]:
        """Every metric key any of these runs has, sorted (a page's column choices), and each
        run's highest step of any metric (its progress, whichever keys a summary kept)."""
        with self.engine.connect() as conn:
            return metrics.keys_and_last_steps(conn, list(run_ids))

    def metric_keys(self, run_id: int) -> list[str]:
        with self.engine.connect() as conn:
            return metrics.keys(conn, run_id)

    # ---- live changes ------------------------------------------------------------------------
    def current_cursors(self) -> tuple[int, int]:
        with self.engine.connect() as conn:
            ev = conn.execute(select(func.coalesce(func.max(models.Event.id), 0))).scalar_one()
            return metrics.max_chunk_id(conn), ev

    def changes_since(self, metric_cursor: int, event_cursor: int, run_ids=None):
        """New points and events since the cursors: (points_by_run, events, (mc, ec))."""
        with self.engine.connect() as conn:
            points, metric_cursor = metrics.new_chunks(conn, metric_cursor, run_ids)
        with self._read() as s:
            q = select(models.Event).where(models.Event.id > event_cursor)
            if run_ids:
                q = q.where(models.Event.run_id.in_(list(run_ids)))
            evs = [entities.Event.of(e) for e in s.scalars(q.order_by(models.Event.id).limit(1000))]
        if evs:
            event_cursor = evs[-1].id
        return points, evs, (metric_cursor, event_cursor)

    # ---- events ------------------------------------------------------------------------------
    def log_event(
        self, run_id: int, kind: str, payload: Mapping | None = None, step: int | None = None
    ):
        with self._write.begin() as s:
            _run_row(s, run_id)
            row = models.Event(run_id=run_id, kind=kind, payload=dict(payload or {}), step=step)
            s.add(row)
            s.flush()
            return entities.Event.of(row)

    def list_events(self, run_id: int, kind: str | None = None, after_id: int | None = None):
        with self._read() as s:
            _run_row(s, run_id)
            q = select(models.Event).where(models.Event.run_id == run_id)
            if kind:
                q = q.where(models.Event.kind == kind)
            if after_id is not None:
                q = q.where(models.Event.id > after_id)
            return [entities.Event.of(e) for e in s.scalars(q.order_by(models.Event.id))]

    # ---- artifacts ---------------------------------------------------------------------------
    def run_dir(self, run_id: int) -> Path:
        return self.files.run_dir(run_id)

    def save_artifact(
        self,
        run_id: int,
        src: str | Path | bytes | BinaryIO,
        path: str,
        kind: str,
        step: int | None = None,
        metadata: Mapping[str, Any] | None = None,
    ) -> entities.Artifact:
        """Copy a file into the run's directory and register it (replacing one at the same path)."""
        rel = self.files.safe_relpath(path)
        self.get_run(run_id)
        rel, size = self.files.write(run_id, rel, src)
        with self._write.begin() as s:
            row = s.scalar(
                select(models.Artifact).where(
                    models.Artifact.run_id == run_id, models.Artifact.path == rel
                )
            )
            if row is None:
                row = models.Artifact(run_id=run_id, path=rel)
                s.add(row)
            row.kind, row.step, row.meta, row.size = kind, step, dict(metadata or {}), size
            row.created_at = utcnow()
            try:
                s.flush()
            except IntegrityError as e:  # a concurrent save of the same path: last one wins
                raise InvalidBatch(f"artifact {rel!r} is being written concurrently", "path") from e
            art = entities.Artifact.of(row)
            s.add(models.Event(run_id=run_id, kind="artifact", step=step, payload=art.to_dict()))
            return art

    def list_artifacts(self, run_id: int, kind: str | None = None) -> list[entities.Artifact]:
        with self._read() as s:
            _run_row(s, run_id)
            q = select(models.Artifact).where(models.Artifact.run_id == run_id)
            if kind:
                q = q.where(models.Artifact.kind == kind)
            rows = s.scalars(
                q.order_by(models.Artifact.step.is_(None), models.Artifact.step, models.Artifact.id)
            )
            return [entities.Artifact.of(r) for r in rows]

    def get_artifact(self, run_id: int, artifact_id: int) -> entities.Artifact:
        with self._read() as s:
            row = s.get(models.Artifact, artifact_id)
            if row is None or row.run_id != run_id:
                raise NotFound(f"artifact {artifact_id} of run {run_id} not found")
            return entities.Artifact.of(row)

    def artifact_file(self, run_id: int, relpath: str) -> Path:
        self.get_run(run_id)
        return self.files.open_path(run_id, relpath)


def _run_row(s, run_id: int) -> models.Run:
    row = s.get(models.Run, run_id)
    if row is None:
        raise NotFound(f"run {run_id} not found")
    return row


def _check_status(status: str) -> None:
    if status not in RUN_STATUSES:
        raise InvalidBatch(f"status must be one of {', '.join(RUN_STATUSES)}", "status")


def order_columns(name: str) -> list[Any]:
    """What `order_by` names, as the expressions to sort by: a runs column, `metrics.KEY` (the
    latest value) or `params.KEY` (numbers by value, then text alphabetically). InvalidBatch
    for anything else."""
    R = models.Run
    if name in ORDERABLE:
        return [getattr(R, name)]
    head, _, key = name.partition(".")
    if key and head in ("metrics", "metric"):
        L = models.LatestMetric
        return [select(L.value).where(L.run_id == R.id, L.key == key).scalar_subquery()]
    if key and head in ("params", "param"):
        P = models.Param
        of_run = (P.run_id == R.id, P.key == key)
        return [select(P.num).where(*of_run).scalar_subquery(),
                select(P.value).where(*of_run).scalar_subquery()]  # fmt: skip
    raise InvalidBatch(
        f"order_by must be one of {', '.join(sorted(ORDERABLE))}, metrics.KEY or params.KEY",
        "order_by",
    )


def _param_row(run_id: int, key: str, text: str) -> models.Param:
    return models.Param(run_id=run_id, key=key, value=text, num=param_number(text))


def _num_or_text(v: Any) -> Any:
    """Filters come in as text; `alpha=0.001` should match a run that logged the float 0.001."""
    if isinstance(v, str):
        try:
            return int(v)
        except ValueError:
            try:
                return float(v)
            except ValueError:
                return v
    return v
