"""`anycost import mlflow`: an MLflow store this test writes with MLflow's own client (a SQLite
database and a `mlruns` directory) becomes runs with the same params, tags, notes, statuses and
full metric histories; a second import skips them."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from support import optional

from storage import Store
from storage.importers.mlflow import import_mlflow
from storage.tracker import Tracker

pytestmark = pytest.mark.timeout(180)  # MLflow creates its SQLite schema with ~30 migrations


def write_mlflow_store(uri: str) -> dict[str, str]:
    """Two experiments as an MLflow user leaves them: finished, failed and still-running runs."""
    client = optional.mlflow().tracking.MlflowClient(tracking_uri=uri)
    ids = {}
    sweep = client.create_experiment("alpha-sweep")
    for alpha, status in ((0.001, "FINISHED"), (0.1, "FAILED")):
        run = client.create_run(
            sweep, run_name=f"alpha-{alpha}", tags={"paper": "", "owner": "ana"},
            start_time=1_700_000_000_000,
        )  # fmt: skip
        rid = run.info.run_id
        client.log_param(rid, "alpha", alpha)
        client.log_param(rid, "method", "penalty")
        for step in range(3):
            client.log_metric(rid, "eval/reward", 0.3 * step + alpha, timestamp=1_700_000_000_000 + step * 1000, step=step * 100)  # fmt: skip
        client.set_tag(rid, "mlflow.note.content", f"alpha {alpha}")
        client.set_terminated(rid, status=status, end_time=1_700_000_100_000)
        ids[f"alpha-{alpha}"] = rid
    other = client.create_experiment("scratch")
    run = client.create_run(other, run_name="open")
    client.log_metric(run.info.run_id, "loss", 1.5)
    ids["open"] = run.info.run_id
    return ids


@pytest.fixture(scope="session")
def empty_mlflow_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An MLflow SQLite store with its schema made (MLflow runs ~40 migrations on a new file,
    seconds each test would otherwise pay), copied by every test that writes one."""
    db = tmp_path_factory.mktemp("mlflow") / "empty.db"
    optional.mlflow().tracking.MlflowClient(tracking_uri=f"sqlite:///{db}").search_experiments()
    return db


@pytest.fixture(autouse=True)
def old_file_stores_allowed(monkeypatch: pytest.MonkeyPatch) -> None:
    """MLflow 3 writes a `mlruns` directory only when asked (the importer reads one unasked)."""
    monkeypatch.setenv("MLFLOW_ALLOW_FILE_STORE", "true")


@pytest.mark.parametrize("kind", ["sqlite", "mlruns"])
def test_import_keeps_params_tags_statuses_and_histories(
    kind: str, store: Store, tmp_path: Path, empty_mlflow_db: Path
) -> None:
    if kind == "sqlite":
        shutil.copyfile(empty_mlflow_db, tmp_path / "mlflow.db")
    uri = (f"sqlite:///{tmp_path / 'mlflow.db'}" if kind == "sqlite"
           else (tmp_path / "mlruns").as_uri())  # fmt: skip
    source = write_mlflow_store(uri)
    tracker = Tracker.from_uri(store.url, data_dir=tmp_path / "data")
    try:
        report = import_mlflow(uri, tracker)
        again = import_mlflow(uri, tracker)
    finally:
        tracker.close()
    assert len(report.imported) == 3 and again.imported == [] and len(again.skipped) == 3
    runs = {r.name: r for r in store.list_runs()[0]}
    assert set(runs) == {"alpha-0.001", "alpha-0.1", "open"}
    done, failed, still_open = runs["alpha-0.001"], runs["alpha-0.1"], runs["open"]
    assert (done.status, failed.status, still_open.status) == ("succeeded", "failed", "killed")
    assert sorted(done.tags) == ["imported:mlflow", "owner:ana", "paper"]
    assert done.notes == "alpha 0.001"
    assert store.get_experiment(done.experiment_id).name == "alpha-sweep"
    params = store.get_params(done.id)
    assert (params["alpha"], params["method"]) == ("0.001", "penalty")
    assert params["import.id"] == f"mlflow:{source['alpha-0.001']}"
    assert params["import.status"] == "FINISHED"
    assert params["import.end_time"].startswith("2023-11-14T22:15:00")
    # the run's own times are MLflow's: the Runs page sorts and the run page shows durations by them
    assert done.started_at.isoformat().startswith("2023-11-14T22:13:20")
    assert (done.ended_at - done.started_at).total_seconds() == 100
    series = store.read_full(done.id)["eval/reward"]
    assert series.steps.tolist() == [0, 100, 200]
    assert series.values.tolist() == pytest.approx([0.001, 0.301, 0.601])
    assert series.wall_times.tolist() == [1_700_000_000.0, 1_700_000_001.0, 1_700_000_002.0]
    assert [r.name for r in store.list_runs(filter="params.alpha < 0.01 and tags.paper")[0]] == [
        "alpha-0.001"
    ]


def test_an_unknown_experiment_is_named(tmp_path: Path, store: Store) -> None:
    uri = (tmp_path / "mlruns").as_uri()
    write_mlflow_store(uri)
    tracker = Tracker.from_uri(store.url, data_dir=tmp_path / "data")
    try:
        with pytest.raises(LookupError, match="no MLflow experiment named nope"):
            import_mlflow(uri, tracker, ["nope", "scratch"])
        assert import_mlflow(uri, tracker, ["scratch"]).imported[0][0] == "scratch/open"
    finally:
        tracker.close()
