"""A run exported as a bundle (storage/run_bundle.py) and imported into another store comes back
as it was: every metric point (durations kept), params, events, the chosen files byte for byte;
it is finished, a second import skips it, and a bundle that is not one is refused in one line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support.paths import REPO
from support.patience import patient

from storage import Store
from storage.importers.bundle import import_bundle
from storage.run_bundle import BundleError, export_run, read_bundle
from storage.tracker import Tracker


@pytest.fixture
def source(tmp_path: Path) -> tuple[Store, int]:
    """A finished run in a SQLite store of its own, with metrics, an event and two files."""
    data = tmp_path / "source"
    tracker = Tracker.from_uri(f"sqlite:///{data / 'anycost.db'}", data_dir=data)
    run_id = tracker.start_run(name="cheetah demo", experiment="table3-cheetah",
                               config={"task": "cheetah-velocity", "target_range": [0.5, 2.0]},
                               task="cheetah-velocity", method="constrained", seed=0,
                               tags=["paper"], notes="trained for the demo")  # fmt: skip
    tracker.log_params({"alpha": 0.1})
    for step in range(0, 5000, 1000):
        tracker.log_metrics({"eval/sampled/z=1/overshoot": -0.01 * step / 1000,
                             "train/loss": 1.0 / (step + 1)}, step, wall_time=1000.0 + step / 100)  # fmt: skip
    tracker.log_event("eval", {"eval/reward": 0.9}, step=4000)
    for name, body in (("checkpoints/step_4000.pt", b"\x00weights"), ("heatmaps/l.png", b"png")):
        f = tmp_path / Path(name).name
        f.write_bytes(body)
        tracker.log_artifact(f, kind="checkpoint" if name.endswith(".pt") else "lambda-heatmap",
                             step=4000, name=name, metadata={"updates": 7})  # fmt: skip
    tracker.set_status("succeeded")
    tracker.close()
    return Store(f"sqlite:///{data / 'anycost.db'}", data), run_id


def test_export_then_import_keeps_the_run(source, db_url: str, tmp_path: Path) -> None:
    src, run_id = source
    keep = [a.to_dict() for a in src.list_artifacts(run_id)]
    bundle_dir = tmp_path / "bundle" / "demo"
    export_run(src, run_id, bundle_dir, keep)
    before = src.read_full(run_id)

    data = tmp_path / "dest"
    tracker = Tracker.from_uri(db_url, data_dir=data)
    try:
        report = import_bundle(bundle_dir, tracker, tags=("demo",))
        again = import_bundle(bundle_dir, tracker, tags=("demo",))
    finally:
        tracker.close()
    (name, new_id, points), = report.imported  # fmt: skip
    assert (name, points) == ("cheetah demo", 10)
    assert again.imported == [] and again.skipped == [("cheetah demo", new_id)]

    dest = Store(db_url, data)
    try:
        run = dest.get_run(new_id)
        assert (run.status, run.task, run.method, run.seed) == (
            "succeeded", "cheetah-velocity", "constrained", 0)  # fmt: skip
        assert run.tags == ["paper", "demo"] and run.notes == "trained for the demo"
        # its duration as it was (the times shifted to the import, as the points are)
        was = src.get_run(run_id)
        assert (run.ended_at - run.started_at).total_seconds() == pytest.approx(
            (was.ended_at - was.started_at).total_seconds(), abs=1e-3
        )
        assert run.config["target_range"] == [0.5, 2.0]
        params = dest.get_params(new_id)
        assert params["alpha"] == src.get_params(run_id)["alpha"] == "0.1"
        assert params["import.id"].startswith("bundle:demo@")
        after = dest.read_full(new_id)
        assert set(after) == set(before)
        for key, s in before.items():
            assert after[key].steps.tolist() == s.steps.tolist()
            assert after[key].values.tolist() == s.values.tolist()
            # shifted to the import, durations kept
            assert np.diff(after[key].wall_times) == pytest.approx(np.diff(s.wall_times))
        (event,) = dest.list_events(new_id, kind="eval")
        assert (event.step, event.payload) == (4000, {"eval/reward": 0.9})
        arts = {a.path: a for a in dest.list_artifacts(new_id)}
        assert set(arts) == {"checkpoints/step_4000.pt", "heatmaps/l.png"}
        assert arts["checkpoints/step_4000.pt"].kind == "checkpoint"
        assert arts["checkpoints/step_4000.pt"].metadata == {"updates": 7}
        ckpt = dest.artifact_file(new_id, "checkpoints/step_4000.pt")
        assert ckpt.read_bytes() == b"\x00weights"
    finally:
        dest.close()
        src.close()


def test_a_manifest_path_outside_the_bundle_is_refused(source, tmp_path: Path) -> None:
    src, run_id = source
    bundle_dir = tmp_path / "b"
    export_run(src, run_id, bundle_dir, [])
    src.close()
    doc = json.loads((bundle_dir / "run.json").read_text())
    doc["artifacts"] = [{"path": "../../etc/passwd", "kind": "checkpoint", "step": 0,
                         "metadata": {}}]  # fmt: skip
    (bundle_dir / "run.json").write_text(json.dumps(doc))
    with pytest.raises(BundleError, match="missing from files/"):
        read_bundle(bundle_dir)
    with pytest.raises(BundleError, match="no run.json"):
        read_bundle(tmp_path)


def _anycost(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "backend.cli", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=patient(120))  # fmt: skip


@pytest.mark.slow  # two commands in processes of their own
def test_import_demo_command_if_empty_and_a_bad_bundle(source, tmp_path: Path) -> None:
    src, run_id = source
    bundle_dir = tmp_path / "demo"
    export_run(src, run_id, bundle_dir, [])
    src.close()
    to = f"sqlite:///{tmp_path / 'data' / 'anycost.db'}"
    r = _anycost("import-demo", "--bundle", str(bundle_dir), "--to", to, "--if-empty")
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-1] == "1 run imported, 0 already there"
    r = _anycost("import-demo", "--bundle", str(bundle_dir), "--to", to, "--if-empty")
    assert r.returncode == 0 and "the store has runs" in r.stdout
    # without --to: the store `anycost serve` would open (here ANYCOST_DATA_DIR's)
    env = {k: v for k, v in os.environ.items() if not k.startswith("ANYCOST_")}
    served = tmp_path / "served"
    r = _anycost(
        "import-demo", "--bundle", str(bundle_dir), env={**env, "ANYCOST_DATA_DIR": str(served)}
    )
    assert r.returncode == 0, r.stderr
    served_store = Store(f"sqlite:///{served / 'anycost.db'}", served)
    assert [run.tags for run in served_store.list_runs()[0]] == [["paper", "demo"]]
    served_store.close()
    r = _anycost("import-demo", "--bundle", str(tmp_path / "nothing"), "--to", to)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        f"anycost import-demo: error: {tmp_path / 'nothing'}: no run.json (not a run bundle)"
    ]
