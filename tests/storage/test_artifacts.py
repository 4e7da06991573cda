"""Artifacts: saved into the run's directory, listed by kind and step, and never read from outside."""

from __future__ import annotations

import io
import os
from pathlib import Path

import pytest

from storage import NotFound, Store, UnsafePath


def test_save_list_get_from_bytes_file_and_path(store: Store, make_run, tmp_path: Path) -> None:
    run = make_run()
    src = tmp_path / "policy.pt"
    src.write_bytes(b"\x00weights" * 100)
    a1 = store.save_artifact(
        run, src, "checkpoints/step_2000.pt", "checkpoint", step=2000, metadata={"reward": 0.8}
    )
    a2 = store.save_artifact(run, b"rrd-bytes", "rollouts/eval_1000.rrd", "rollout", step=1000)
    a3 = store.save_artifact(run, io.BytesIO(b"{}"), "config.json", "config")

    assert (a1.path, a1.kind, a1.step, a1.metadata, a1.size) == (
        "checkpoints/step_2000.pt",
        "checkpoint",
        2000,
        {"reward": 0.8},
        800,
    )
    assert store.artifact_file(run, a1.path).read_bytes() == src.read_bytes()
    assert store.artifact_file(run, "rollouts/eval_1000.rrd").read_bytes() == b"rrd-bytes"
    assert (store.run_dir(run) / "config.json").read_bytes() == b"{}"
    # sorted by step, artifacts without a step last
    assert [a.id for a in store.list_artifacts(run)] == [a2.id, a1.id, a3.id]
    assert [a.id for a in store.list_artifacts(run, kind="checkpoint")] == [a1.id]
    assert store.get_artifact(run, a2.id).path == "rollouts/eval_1000.rrd"
    assert a1.to_dict()["metadata"] == {"reward": 0.8}


def test_saving_the_same_path_replaces_it(store: Store, make_run) -> None:
    run = make_run()
    first = store.save_artifact(run, b"old", "latest.pt", "checkpoint", step=1)
    second = store.save_artifact(run, b"newer", "latest.pt", "checkpoint", step=2)
    assert second.id == first.id and second.step == 2 and second.size == 5
    assert [a.step for a in store.list_artifacts(run)] == [2]
    assert store.artifact_file(run, "latest.pt").read_bytes() == b"newer"
    assert not list(store.run_dir(run).glob("*.part"))


def test_unknown_artifact_and_run(store: Store, make_run) -> None:
    run, other = make_run(), make_run()
    art = store.save_artifact(run, b"x", "a.bin", "blob")
    with pytest.raises(NotFound):
        store.get_artifact(other, art.id)  # an id of another run
    with pytest.raises(NotFound):
        store.get_artifact(run, art.id + 100)
    with pytest.raises(NotFound):
        store.artifact_file(run, "missing.bin")
    with pytest.raises(NotFound):
        store.artifact_file(9999, "a.bin")
    with pytest.raises(NotFound):
        store.save_artifact(9999, b"x", "a.bin", "blob")
    with pytest.raises(NotFound):
        store.list_artifacts(9999)


ESCAPES = [
    "../secret.txt",
    "../../secret.txt",
    "a/../../secret.txt",
    "checkpoints/../../1/x",
    "/etc/passwd",
    "//etc/passwd",
    "",
    " ",
    ".",
    "a\\..\\..\\secret.txt",
    "c:/windows",
    "x\x00.txt",
]


@pytest.mark.parametrize("path", ESCAPES)
def test_reading_outside_the_run_dir_is_refused(store: Store, make_run, path: str) -> None:
    run = make_run()
    secret = store.data_dir / "secret.txt"
    secret.write_text("do not serve")
    store.save_artifact(run, b"ok", "ok.txt", "note")
    with pytest.raises(UnsafePath):
        store.artifact_file(run, path)


@pytest.mark.parametrize("path", ESCAPES)
def test_writing_outside_the_run_dir_is_refused(store: Store, make_run, path: str) -> None:
    run = make_run()
    with pytest.raises(UnsafePath):
        store.save_artifact(run, b"evil", path, "note")
    assert store.list_artifacts(run) == []
    assert not (store.data_dir / "secret.txt").exists()


def test_another_runs_files_are_out_of_reach(store: Store, make_run) -> None:
    a, b = make_run(), make_run()
    store.save_artifact(b, b"theirs", "x.bin", "blob")
    with pytest.raises(UnsafePath):
        store.artifact_file(a, f"../{b}/x.bin")


def test_symlinks_pointing_outside_are_refused(store: Store, make_run, tmp_path: Path) -> None:
    run = make_run()
    store.save_artifact(run, b"inside", "real.txt", "note")
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.txt").write_text("nope")
    rd = store.run_dir(run)
    os.symlink(outside / "secret.txt", rd / "link.txt")
    os.symlink(outside, rd / "linkdir")
    os.symlink(rd / "real.txt", rd / "inner-link.txt")  # stays inside: allowed

    for path in ("link.txt", "linkdir/secret.txt"):
        with pytest.raises(UnsafePath):
            store.artifact_file(run, path)
        with pytest.raises(UnsafePath):
            store.save_artifact(run, b"overwrite", path, "note")
    assert (outside / "secret.txt").read_text() == "nope"
    assert store.artifact_file(run, "inner-link.txt").read_bytes() == b"inside"


def test_relative_path_is_normalised(store: Store, make_run) -> None:
    run = make_run()
    art = store.save_artifact(run, b"x", "./heatmaps//step_10.npz", "heatmap", step=10)
    assert art.path == "heatmaps/step_10.npz"
    assert store.artifact_file(run, "heatmaps/./step_10.npz").read_bytes() == b"x"
