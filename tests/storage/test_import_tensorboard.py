"""`anycost import tensorboard`: event files written by PyTorch's SummaryWriter (what users have)
become runs with the same scalars, steps, wall times and hparams; a second import skips them."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
from support import optional

from storage import Store
from storage.importers.tensorboard import import_dir
from storage.importers.tfevents import EventFileError, read_run_dir
from storage.tracker import Tracker


@pytest.fixture
def logdir(tmp_path: Path) -> Path:
    """Two runs as a PyTorch script writes them: one with hparams (PyTorch puts them in a
    timestamped child directory), one nested, with TF2-style tensor scalars."""
    root = tmp_path / "tb"
    w = optional.tensorboard().SummaryWriter(str(root / "lr-0.01"))
    for step in range(0, 50, 10):
        w.add_scalar("train/loss", 1.0 / (step + 1), step, walltime=1_700_000_000 + step)
        w.add_scalar("eval/reward", 0.1 * step, step, walltime=1_700_000_000 + step)
    w.add_hparams({"lr": 0.01, "optimizer": "adam", "layers": 3}, {"hparam/final": 0.9})
    w.close()
    w = optional.tensorboard().SummaryWriter(str(root / "group" / "lr-0.1"))
    for step in (5, 7):
        w.add_scalar("train/loss", 2.5 * step, step, new_style=True, double_precision=True)
    w.close()
    return root


def test_event_files_read_as_written(logdir: Path) -> None:
    log = read_run_dir(logdir / "lr-0.01")
    assert [(s, v, t) for s, v, t in log.scalars["eval/reward"]] == [
        (step, 0.1 * step, 1_700_000_000 + step) for step in range(0, 50, 10)
    ]  # float32 on disk, read back as the decimals written
    nested = read_run_dir(logdir / "group" / "lr-0.1")
    assert [(s, v) for s, v, _ in nested.scalars["train/loss"]] == [(5, 12.5), (7, 17.5)]


def test_import_makes_one_run_per_directory_with_its_hparams(
    logdir: Path, store: Store, tmp_path: Path
) -> None:
    tracker = Tracker.from_uri(store.url, data_dir=tmp_path / "data")
    try:
        report = import_dir(logdir, tracker)
        again = import_dir(logdir, tracker)
    finally:
        tracker.close()
    assert sorted(name for name, _, _ in report.imported) == ["group/lr-0.1", "lr-0.01"]
    runs = {r.name: r for r in store.list_runs()[0]}
    assert set(runs) == {"group/lr-0.1", "lr-0.01"}  # the hparams child joined its parent
    run = runs["lr-0.01"]
    assert run.status == "succeeded" and run.tags == ["imported:tensorboard"]
    params = store.get_params(run.id)
    assert (params["lr"], params["optimizer"], params["layers"]) == ("0.01", "adam", "3.0")
    assert params["import.source"] == "tensorboard"
    assert params["import.first_event"].startswith("2023-11-14T22:13:20")
    assert run.started_at.isoformat().startswith("2023-11-14T22:13:20")  # the first event's time
    assert run.ended_at.isoformat()[:19] == params["import.last_event"][:19]  # the last event's
    full = store.read_full(run.id)
    assert full["eval/reward"].steps.tolist() == [0, 10, 20, 30, 40]
    assert full["eval/reward"].values.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert full["eval/reward"].wall_times.tolist() == [1_700_000_000 + s for s in range(0, 50, 10)]
    assert full["hparam/final"].values.tolist() == [0.9]
    assert store.get_experiment(run.experiment_id).name == "tb"
    # filtered like any other run
    assert [r.name for r in store.list_runs(filter="params.lr < 0.05")[0]] == ["lr-0.01"]
    # importing the directory again adds nothing
    assert again.imported == [] and sorted(again.skipped) == sorted(
        (r.name, r.id) for r in runs.values()
    )


def test_a_file_that_is_not_an_event_file_is_one_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "tb" / "run"
    bad.mkdir(parents=True)
    record = b"\xff" * 20
    (bad / "events.out.tfevents.1.host").write_bytes(
        struct.pack("<Q", len(record)) + b"\0" * 4 + record + b"\0" * 4
    )
    with pytest.raises(EventFileError, match="not a TensorBoard event file"):
        read_run_dir(bad)


def test_a_truncated_last_record_is_left_out(logdir: Path) -> None:
    [f] = [p for p in (logdir / "group" / "lr-0.1").iterdir() if "tfevents" in p.name]
    f.write_bytes(f.read_bytes()[:-7])  # the writer died inside its last record
    assert [s for s, _, _ in read_run_dir(f.parent).scalars["train/loss"]] == [5]


def test_a_garbled_record_length_ends_the_file_without_reading_it(logdir: Path) -> None:
    [f] = [p for p in (logdir / "group" / "lr-0.1").iterdir() if "tfevents" in p.name]
    with f.open("ab") as out:  # a length of 2^62 bytes: records() must not try to read it
        out.write(struct.pack("<Q", 2**62) + b"\0" * 4 + b"x" * 100)
    assert [s for s, _, _ in read_run_dir(f.parent).scalars["train/loss"]] == [5, 7]


def test_an_import_cut_short_is_marked_failed_and_imported_again(
    logdir: Path, store: Store, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    tracker = Tracker.from_uri(store.url, data_dir=tmp_path / "data")
    calls = {"n": 0}
    real = tracker.log_metrics

    def failing(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt  # Ctrl-C in the middle of the first run
        return real(*args, **kwargs)

    try:
        monkeypatch.setattr(tracker, "log_metrics", failing)
        with pytest.raises(KeyboardInterrupt):
            import_dir(logdir, tracker)
        monkeypatch.setattr(tracker, "log_metrics", real)
        # group/lr-0.1 (2 points) came in whole; lr-0.01 was cut at its first point
        [cut] = store.list_runs(status="failed")[0]
        assert cut.name == "lr-0.01" and "import.id" not in store.get_params(cut.id)
        again = import_dir(logdir, tracker)  # the cut run comes in again, in full
    finally:
        tracker.close()
    assert [name for name, _, _ in again.imported] == ["lr-0.01"]
    assert [name for name, _ in again.skipped] == ["group/lr-0.1"]
    full = {r.name: r for r in store.list_runs(status="succeeded")[0]}
    assert store.read_full(full["lr-0.01"].id)["eval/reward"].steps.tolist() == [0, 10, 20, 30, 40]


def test_a_metric_key_the_store_cannot_hold_is_left_out_and_said_so(
    tmp_path: Path, store: Store
) -> None:
    w = optional.tensorboard().SummaryWriter(str(tmp_path / "tb" / "run"))
    w.add_scalar("k" * 300, 1.0, 0)
    w.add_scalar("loss", 0.5, 0)
    w.close()
    tracker = Tracker.from_uri(store.url, data_dir=tmp_path / "data")
    try:
        report = import_dir(tmp_path / "tb", tracker)
    finally:
        tracker.close()
    assert report.dropped_keys == {"k" * 300: 1}
    assert any("left out 1 points of the metric" in line for line in report.lines())
    assert list(store.read_full(report.imported[0][1])) == ["loss"]


def test_a_field_of_the_wrong_wire_type_is_an_event_file_error(tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    good = b"\x09" + struct.pack("<d", 1.0)  # wall_time
    bad = b"\x2a\x04\x0a\x02\x08\x05"  # a summary value whose tag is a varint
    data = b""
    for record in (good, bad):
        data += struct.pack("<Q", len(record)) + b"\0" * 4 + record + b"\0" * 4
    (run / "events.out.tfevents.2.host").write_bytes(data)
    with pytest.raises(EventFileError, match="record 1 does not decode"):
        read_run_dir(run)
