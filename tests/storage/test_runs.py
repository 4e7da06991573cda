"""Experiments and runs: create, read, filter, update, status times, delete with everything."""

from __future__ import annotations

import pytest

from storage import Conflict, InvalidBatch, NotFound, Store


def test_create_and_get_run_with_flattened_params(store: Store) -> None:
    cfg = {"task": "cartpole-swingup", "alpha": 0.001, "mpo": {"epsilon": 0.1, "dual": True}}
    run = store.create_run(
        experiment="sweep",
        config=cfg,
        tags=["baseline", "seed-sweep"],
        notes="first try",
        seed=3,
        task="cartpole-swingup",
        method="penalty",
    )
    got = store.get_run(run.id)
    assert got.name == f"run-{run.id}"  # a name is made up when none is given
    assert got.status == "queued" and got.started_at is None and got.ended_at is None
    assert got.config == cfg
    assert got.tags == ["baseline", "seed-sweep"]
    assert (got.seed, got.task, got.method, got.notes) == (
        3,
        "cartpole-swingup",
        "penalty",
        "first try",
    )
    assert store.get_params(run.id) == {
        "task": "cartpole-swingup",
        "alpha": "0.001",
        "mpo.epsilon": "0.1",
        "mpo.dual": "true",
    }
    exp = store.get_experiment(got.experiment_id)
    assert exp.name == "sweep"
    assert [e.name for e in store.list_experiments()] == ["sweep"]
    d = got.to_dict()
    assert d["id"] == run.id and isinstance(d["created_at"], str)


def test_unknown_run_and_experiment_raise_not_found(store: Store) -> None:
    with pytest.raises(NotFound):
        store.get_run(999)
    with pytest.raises(NotFound):
        store.create_run(experiment=999)
    with pytest.raises(NotFound):
        store.set_status(999, "running")
    with pytest.raises(NotFound):
        store.delete_run(999)


def test_experiments_create_and_get_or_create(store: Store) -> None:
    a = store.create_experiment("cartpole", "swing-up sweeps")
    assert store.get_or_create_experiment("cartpole").id == a.id
    b = store.get_or_create_experiment("humanoid")
    assert b.id != a.id
    with pytest.raises(Conflict):  # HTTP 409
        store.create_experiment("cartpole")
    run = store.create_run(experiment=a.id)
    assert store.get_run(run.id).experiment_id == a.id


def test_status_sets_times_and_rejects_unknown(store: Store) -> None:
    run = store.create_run()
    running = store.set_status(run.id, "running")
    assert running.started_at is not None and running.ended_at is None
    done = store.set_status(run.id, "succeeded")
    assert done.ended_at is not None
    assert done.to_dict()["started_at"] == running.to_dict()["started_at"]
    assert done.to_dict()["ended_at"] >= done.to_dict()["started_at"]
    with pytest.raises(InvalidBatch) as e:
        store.set_status(run.id, "exploded")
    assert e.value.field == "status"
    assert store.create_run(status="running").started_at is not None


def test_times_read_back_are_timezone_aware(store: Store) -> None:
    """Stored times are UTC; a run read back must compare with datetime.now(UTC) (the scheduler's
    heartbeat checks do), which a naive datetime cannot."""
    from datetime import UTC, datetime

    run = store.set_status(store.create_run().id, "running")
    again = store.get_run(run.id)
    for t in (again.created_at, again.started_at, again.updated_at):
        assert t.tzinfo is not None
        assert t <= datetime.now(UTC)
    assert again.started_at == run.started_at


def test_update_run(store: Store) -> None:
    run = store.create_run(name="a", tags=["x"])
    up = store.update_run(run.id, tags=["y", "z"], notes="looks good", name="b")
    assert (up.tags, up.notes, up.name) == (["y", "z"], "looks good", "b")
    assert store.get_run(run.id).tags == ["y", "z"]
    # fields not given stay as they are
    assert store.update_run(run.id, notes="again").tags == ["y", "z"]


def test_log_params_merges_and_overwrites(store: Store) -> None:
    run = store.create_run(config={"alpha": 0.1})
    store.log_params(run.id, {"alpha": 0.2, "net": {"width": 256}})
    assert store.get_params(run.id) == {"alpha": "0.2", "net.width": "256"}


@pytest.fixture
def six_runs(store: Store) -> dict[str, int]:
    runs = {
        "c1": store.create_run(
            name="cart constrained",
            task="cartpole-swingup",
            method="constrained",
            tags=["paper"],
            config={"bound": 0.9, "alpha": 0.001},
        ),
        "c2": store.create_run(
            name="cart penalty",
            task="cartpole-swingup",
            method="penalty",
            config={"alpha": 0.001},
            notes="Fixed penalty baseline",
        ),
        "c3": store.create_run(
            task="cartpole-swingup", method="penalty", config={"alpha": 0.0001}, tags=["paper"]
        ),
        "h1": store.create_run(
            name="humanoid stand", task="humanoid-stand", method="constrained", tags=["big"]
        ),
        "h2": store.create_run(
            task="humanoid-walk", method="unconstrained", config={"alpha": 3e-3}
        ),
        "v1": store.create_run(
            experiment="velocity", task="cheetah-velocity", method="constrained", seed=1
        ),
    }
    ids = {k: r.id for k, r in runs.items()}
    store.set_status(ids["c1"], "running")
    store.set_status(ids["h1"], "running")
    store.set_status(ids["c2"], "failed")
    return ids


def _ids(result: tuple[list, int]) -> set[int]:
    runs, total = result
    assert total == len(runs)
    return {r.id for r in runs}


def test_filters(store: Store, six_runs: dict[str, int]) -> None:
    r = six_runs
    assert _ids(store.list_runs()) == set(r.values())
    assert _ids(store.list_runs(status="running")) == {r["c1"], r["h1"]}
    assert _ids(store.list_runs(status=["running", "failed"])) == {r["c1"], r["h1"], r["c2"]}
    assert _ids(store.list_runs(tag="paper")) == {r["c1"], r["c3"]}
    assert _ids(store.list_runs(task="cartpole-swingup")) == {r["c1"], r["c2"], r["c3"]}
    assert _ids(store.list_runs(method="constrained")) == {r["c1"], r["h1"], r["v1"]}
    assert _ids(store.list_runs(task="cartpole-swingup", method="penalty")) == {r["c2"], r["c3"]}
    # params come in as query text and match what the run logged as a float
    assert _ids(store.list_runs(params={"alpha": "0.001"})) == {r["c1"], r["c2"]}
    assert _ids(store.list_runs(params={"alpha": "1e-3"})) == {r["c1"], r["c2"]}
    assert _ids(store.list_runs(params={"alpha": "0.001", "bound": "0.9"})) == {r["c1"]}
    assert _ids(store.list_runs(params={"alpha": "0.5"})) == set()
    velocity = store.get_run(r["v1"]).experiment_id
    assert _ids(store.list_runs(experiment_id=velocity)) == {r["v1"]}
    # search: name, task, method, notes, case-insensitive
    assert _ids(store.list_runs(search="HUMANOID")) == {r["h1"], r["h2"]}
    assert _ids(store.list_runs(search="baseline")) == {r["c2"]}
    assert _ids(store.list_runs(search="cheetah")) == {r["v1"]}
    assert _ids(store.list_runs(search="no such thing")) == set()


def test_order_limit_offset(store: Store, six_runs: dict[str, int]) -> None:
    ids = sorted(six_runs.values())
    runs, total = store.list_runs(order_by="id")
    assert [x.id for x in runs] == ids and total == 6
    runs, total = store.list_runs(order_by="-id", limit=2, offset=1)
    assert [x.id for x in runs] == ids[::-1][1:3]
    assert total == 6  # the count is of all matches, not of the page
    with pytest.raises(InvalidBatch) as e:
        store.list_runs(order_by="-password")
    assert e.value.field == "order_by"


def test_sorting_by_a_column_with_gaps_is_the_same_on_both_databases(store: Store) -> None:
    """Paged by the database: runs without a seed come last in both directions, as the Runs
    table sorts them (PostgreSQL's own default puts them first descending), ties in id order."""
    ids = [store.create_run(seed=n).id for n in (2, None, 1, 0, 2)]
    asc, total = store.list_runs(order_by="seed")
    assert [r.seed for r in asc] == [0, 1, 2, 2, None] and total == 5
    assert [r.id for r in asc][2:4] == [ids[0], ids[4]]  # the tie keeps id order
    desc, _ = store.list_runs(order_by="-seed")
    assert [r.seed for r in desc] == [2, 2, 1, 0, None]
    page, total = store.list_runs(order_by="seed", limit=2, offset=3)
    assert [r.seed for r in page] == [2, None] and total == 5
    tagged, total = store.list_runs(tag="missing", order_by="name")
    assert tagged == [] and total == 0


def test_delete_removes_metrics_artifacts_events_and_dir(store: Store) -> None:
    keep = store.create_run(name="keep").id
    gone = store.create_run(name="gone", config={"alpha": 1}).id
    for run in (keep, gone):
        store.write_batch(run, {"train/loss": {"step": [1, 2, 3], "value": [3.0, 2.0, 1.0]}})
        store.save_artifact(run, b"weights", "checkpoints/step_3.pt", "checkpoint", step=3)
        store.log_event(run, "eval", {"reward": 1.0}, step=3)
    run_dir = store.run_dir(gone)
    assert (run_dir / "checkpoints" / "step_3.pt").read_bytes() == b"weights"

    store.delete_run(gone)

    with pytest.raises(NotFound):
        store.get_run(gone)
    assert not run_dir.exists()
    assert store.read_series([gone])[gone] == {}
    assert store.metric_summary(gone) == {}
    assert store.metric_keys(gone) == []
    assert store.get_params([gone]) == {gone: {}}
    assert _ids(store.list_runs()) == {keep}
    # the other run is untouched
    assert store.read_series([keep])[keep]["train/loss"]["value"] == [3.0, 2.0, 1.0]
    assert [a.path for a in store.list_artifacts(keep)] == ["checkpoints/step_3.pt"]
    assert store.artifact_file(keep, "checkpoints/step_3.pt").read_bytes() == b"weights"
    assert [e.kind for e in store.list_events(keep)] == ["artifact", "eval"]
    # no row of the deleted run is left behind in any table
    with store.engine.connect() as conn:
        for table in ("metrics", "latest_metrics", "params", "artifacts", "events"):
            n = conn.exec_driver_sql(f"SELECT count(*) FROM {table} WHERE run_id = {gone}").scalar()
            assert n == 0, table
