"""Entities are read from their rows by field name: each field must name a column of its table,
and a JSON column left NULL (a row written by hand or by an older schema) reads as empty."""

from __future__ import annotations

from dataclasses import fields

import pytest
from sqlalchemy import inspect, update

from storage import Store, entities, models
from storage.jobs import JobQueue

PAIRS = [
    (entities.Experiment, models.Experiment),
    (entities.Run, models.Run),
    (entities.Artifact, models.Artifact),
    (entities.Event, models.Event),
    (entities.Job, models.Job),
    (entities.Sweep, models.Sweep),
]


@pytest.mark.parametrize(("entity", "model"), PAIRS, ids=lambda c: c.__name__)
def test_every_field_names_a_column(entity: type, model: type) -> None:
    columns = set(inspect(model).column_attrs.keys())
    for f in fields(entity):
        assert entity._columns.get(f.name, f.name) in columns, f"{entity.__name__}.{f.name}"


def test_null_json_columns_read_as_empty_and_are_not_shared(store: Store) -> None:
    queue = JobQueue(store)
    job = queue.submit({"task": "cartpole-swingup"}, tags=["a"])
    with store.write_engine.begin() as conn:
        conn.execute(update(models.Run).where(models.Run.id == job.run_id).values(tags=None))
        conn.execute(update(models.Job).where(models.Job.id == job.id).values(config=None))
    run, again = store.get_run(job.run_id), queue.get(job.id)
    assert (run.tags, again.config) == ([], {})
    first, second = store.get_run(job.run_id), store.get_run(job.run_id)
    first.config["x"] = 1  # a reader changing its copy changes nobody else's
    assert "x" not in second.config
