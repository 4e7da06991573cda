"""A training run with ``record_rollouts``: its .rrd files load back with rerun's own reader
and hold what a user scrubs (every geom, one row per step, λ heatmaps of the configured
shape); the .npz states replay to the recorded poses; the backend serves all of it."""

from __future__ import annotations

import subprocess
from collections import defaultdict
from pathlib import Path
from urllib.parse import quote

import mujoco
import numpy as np
import pytest
from rerun.chunk import RrdReader
from support import patience
from support.paths import REPO
from support.recorded import HEATMAP_SHAPE, RecordedRun
from support.server import ServerProcess

from trainer.recording import scene
from trainer.scene.rollout import load_rollout
from trainer.tasks import make_env

pytestmark = pytest.mark.slow  # the session's recorded run and `anycost serve`

RERUN_CLI = REPO / ".venv" / "bin" / "rerun"


def _download(recording_server: ServerProcess, run_id: int, path: str, dest: Path) -> Path:
    r = patience.get(f"{recording_server.url}/api/rerun/runs/{run_id}/rrd/{path}")
    r.raise_for_status()
    out = dest / Path(path).name
    out.write_bytes(r.content)
    return out


def _entities(path: Path) -> dict[str, dict]:
    """entity path → {"rows": rows on the step/train_step timeline, "static": components,
    "chunks": the chunks' record batches}."""
    out: dict[str, dict] = defaultdict(lambda: {"rows": 0, "static": set(), "batches": []})
    for ch in RrdReader(path).stream():
        e = out[ch.entity_path]
        batch = ch.to_record_batch()
        if ch.is_static:
            e["static"].update(batch.schema.names)
        else:
            e["rows"] += ch.num_rows
        e["batches"].append(batch)
    return out


def _column(batches: list, name: str) -> list:
    return [v for b in batches if name in b.schema.names for v in b.column(name).to_pylist()]


@pytest.fixture(scope="module")
def rollout(recorded: RecordedRun, recording_server: ServerProcess, tmp_path_factory) -> dict:
    arts = recorded.files("rerun-rollout")
    assert arts, "no rollout was recorded"
    last = arts[-1]
    path = _download(
        recording_server, recorded.run_id, last["path"], tmp_path_factory.mktemp("rrd")
    )
    return {"artifact": last, "path": path, "entities": _entities(path)}


def test_every_evaluation_is_recorded_with_its_states(recorded: RecordedRun):
    steps = sorted({a["step"] for a in recorded.files("rerun-rollout")})
    assert steps == [150, 300]  # evaluations at 150 and 300 (the last one is also the final one)
    assert sorted(a["step"] for a in recorded.files("rollout-states")) == steps
    assert sorted(a["step"] for a in recorded.files("lambda-heatmap")) == steps
    assert [a["path"] for a in recorded.files("rerun-training")] == ["rerun/training.rrd"]


def test_rrd_verifies_with_the_rerun_cli(rollout):
    res = subprocess.run(
        [str(RERUN_CLI), "rrd", "verify", str(rollout["path"])], capture_output=True, text=True
    )
    assert res.returncode == 0, res.stderr


def test_rollout_holds_geometry_for_every_geom(recorded: RecordedRun, rollout):
    model = make_env(recorded.cfg.task).physics.model.ptr
    ents = rollout["entities"]
    shapes = ("Boxes3D", "Ellipsoids3D", "Capsules3D", "Cylinders3D", "Mesh3D")
    for g in range(model.ngeom):
        path = "/" + scene.geom_entity(model, g)
        assert path in ents, f"geom {g} missing"
        comps = ents[path]["static"]
        assert any(c.startswith(shapes) for c in comps), (path, comps)
        assert "Transform3D:translation" in comps
    # the cart moves: one pose per step
    cart = "/" + scene.body_entity(
        model, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "cart")
    )
    assert ents[cart]["rows"] == rollout["artifact"]["metadata"]["episode_steps"]


def test_series_have_one_row_per_episode_step(recorded: RecordedRun, rollout):
    n = rollout["artifact"]["metadata"]["episode_steps"]
    assert n == recorded.cfg.eval_max_steps
    ents = rollout["entities"]
    expected = ["/series/reward", "/series/cost/control_norm", "/series/action/slide",
                "/series/critic/q_r", "/series/critic/q_c/control_norm", "/series/critic/v_bar",
                "/series/critic/margin", "/series/critic/lambda"]  # fmt: skip
    for key in expected:
        assert ents[key]["rows"] == n, key
        steps = _column(ents[key]["batches"], "step")
        assert sorted(steps) == list(range(n)), key
    # margin = Q_r − V̄_r, with V̄_r = r̄/(1−γ) (Sec. III-A)
    q_r = np.array(_column(ents["/series/critic/q_r"]["batches"], "Scalars:scalars")).ravel()
    v_bar = np.array(_column(ents["/series/critic/v_bar"]["batches"], "Scalars:scalars")).ravel()
    margin = np.array(_column(ents["/series/critic/margin"]["batches"], "Scalars:scalars")).ravel()
    np.testing.assert_allclose(v_bar, recorded.cfg.bound / (1 - recorded.cfg.gamma))
    np.testing.assert_allclose(margin, q_r - v_bar, rtol=1e-5, atol=1e-4)


def test_rollout_shows_the_heatmap_of_its_evaluation(rollout):
    tensors = _column(rollout["entities"]["/lambda/heatmap"]["batches"], "Tensor:data")
    nx, ny = HEATMAP_SHAPE
    assert tensors and tensors[0][0]["shape"] == [ny, nx]


def test_training_recording_has_one_heatmap_per_evaluation(
    recorded: RecordedRun, recording_server, tmp_path
):
    path = _download(recording_server, recorded.run_id, "rerun/training.rrd", tmp_path)
    ents = _entities(path)
    hm = ents["/lambda/heatmap"]
    nx, ny = HEATMAP_SHAPE
    tensors = _column(hm["batches"], "Tensor:data")
    assert len(tensors) == 2  # evaluations at 150 and 300 (not again at the end)
    for t in tensors:
        assert t[0]["shape"] == [ny, nx]
        lam = np.asarray(t[0]["buffer"])
        assert np.all(lam >= recorded.trainer.learner.lam_min - 1e-6)
        assert np.all(lam <= recorded.trainer.learner.lam_max + 1e-6)
    assert len(set(_column(hm["batches"], "train_step"))) >= 2  # taken at different updates
    assert ents["/metrics/eval/reward"]["rows"] >= 1


def test_states_npz_replays_to_the_recorded_poses(
    recorded: RecordedRun, rollout, recording_server, tmp_path
):
    """Setting qpos from the .npz and running forward kinematics gives the .rrd's body poses;
    the viser viewer's loader reads the file."""
    art = next(
        a for a in recorded.files("rollout-states") if a["step"] == rollout["artifact"]["step"]
    )
    r = patience.get(f"{recording_server.url}/api/runs/{recorded.run_id}/files/{art['path']}")
    (tmp_path / "s.npz").write_bytes(r.content)
    states = np.load(tmp_path / "s.npz")
    n = rollout["artifact"]["metadata"]["episode_steps"]
    model = make_env(recorded.cfg.task).physics.model.ptr
    # one row per state s_0 … s_T (row 0: after the reset)
    shapes = {"qpos": (n + 1, model.nq), "qvel": (n + 1, model.nv), "time": (n + 1,),
              "reward": (n + 1,), "cost": (n + 1,), "lambda": (n + 1,), "goal": (n + 1,),
              "action": (n + 1, model.nu), "q_r": (n + 1,)}  # fmt: skip
    for key, shape in shapes.items():
        assert states[key].shape == shape, key
    assert np.all(np.diff(states["time"]) > 0) and states["reward"][0] == 0
    assert np.all(np.isfinite(states["lambda"])) and np.all(np.isnan(states["goal"]))
    assert str(states["task"]) == recorded.cfg.task
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "pole_1")
    ent = rollout["entities"]["/" + scene.body_entity(model, b)]
    rec_xyz = np.array(_column(ent["batches"], "Transform3D:translation"))[:, 0]  # 1 per row
    rec_steps = _column(ent["batches"], "step")
    rec_quat = np.array(_column(ent["batches"], "Transform3D:quaternion"))[:, 0]
    data = mujoco.MjData(model)
    for t in (0, n // 2, n - 1):  # the .rrd's step t is the state after it: row t + 1
        data.qpos[:], data.qvel[:] = states["qpos"][t + 1], states["qvel"][t + 1]
        mujoco.mj_kinematics(model, data)
        i = rec_steps.index(t)
        np.testing.assert_allclose(rec_xyz[i], data.xpos[b], atol=1e-5)
        np.testing.assert_allclose(rec_quat[i], scene.xyzw(data.xquat[b]), atol=1e-5)
    # the rrd's reward series is the npz's reward, step by step
    ents = rollout["entities"]["/series/reward"]["batches"]
    by_step = dict(zip(_column(ents, "step"), _column(ents, "Scalars:scalars"), strict=True))
    rewards = np.array([by_step[t] for t in range(n)]).ravel()
    np.testing.assert_allclose(rewards, states["reward"][1:], rtol=1e-6)
    loaded = load_rollout(tmp_path / "s.npz")
    assert len(loaded) == n + 1 and loaded.task == recorded.cfg.task
    # the .npz holds λ = exp(λ') at s_0 … s_T, the .rrd λ'(s_t) at its steps t = 0 … T − 1
    ents = rollout["entities"]["/series/critic/lambda"]["batches"]
    by_step = dict(zip(_column(ents, "step"), _column(ents, "Scalars:scalars"), strict=True))
    lam_raw = np.array([by_step[t] for t in range(n)]).ravel()
    np.testing.assert_allclose(states["lambda"][:n], np.exp(lam_raw), rtol=1e-5)


def test_heatmap_png_has_the_configured_grid(recorded: RecordedRun, recording_server):
    art = recorded.files("lambda-heatmap")[-1]
    png = patience.get(
        f"{recording_server.url}/api/runs/{recorded.run_id}/files/{art['path']}"
    ).content
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
    nx, ny = HEATMAP_SHAPE
    assert (w % nx, h % ny, w // nx) == (0, 0, h // ny)  # square cells of the grid
    meta = art["metadata"]
    assert (meta["x"]["points"], meta["y"]["points"]) == HEATMAP_SHAPE
    assert meta["x"]["name"].startswith("pole angle") and meta["y"]["name"].startswith(
        "pole angular"
    )


def test_recordings_listing_and_rrd_headers(recorded: RecordedRun, recording_server: ServerProcess):
    body = patience.get(
        f"{recording_server.url}/api/rerun/runs/{recorded.run_id}/recordings"
    ).json()
    kinds = [r["kind"] for r in body["recordings"]]
    assert kinds.count("rerun-rollout") == 2 and kinds.count("rerun-training") == 1
    assert len(body["heatmaps"]) == 2 and body["live_url"] is None  # the run has ended
    rec = body["recordings"][0]
    assert rec["viewer_url"].startswith(f"{recording_server.url}/api/rerun/viewer/?")
    assert rec["viewer_url"].endswith("url=" + quote(rec["url"], safe=""))
    r = patience.get(rec["url"])
    assert r.status_code == 200 and r.headers["access-control-allow-origin"] == "*"
    assert r.headers["content-type"] == "application/octet-stream"


def test_bad_requests_get_clear_errors(recorded: RecordedRun, recording_server: ServerProcess):
    api = f"{recording_server.url}/api/rerun"
    assert patience.get(f"{api}/runs/999999/recordings").status_code == 404
    r = patience.get(f"{api}/runs/{recorded.run_id}/rrd/rerun/rollout_step_150.npz")
    assert r.status_code == 422 and ".rrd" in r.text
    assert patience.get(f"{api}/runs/{recorded.run_id}/rrd/..%2F..%2Fx.rrd").status_code in (
        400,
        404,
    )
    assert patience.get(f"{api}/experiments/999999/pareto.rrd").status_code == 404
    r = patience.get(f"{api}/sweeps/999999/pareto.rrd")
    assert r.status_code == 404 and "no runs" in r.text
    assert patience.get(f"{api}/viewer/secrets.txt").status_code == 404


def test_pareto_recording_has_a_point_per_run_and_evaluation(
    recorded: RecordedRun, recording_server, tmp_path
):
    run = patience.get(f"{recording_server.url}/api/runs/{recorded.run_id}").json()
    url = f"{recording_server.url}/api/rerun/experiments/{run['experiment_id']}/pareto.rrd"
    listing = patience.get(
        f"{recording_server.url}/api/rerun/runs/{recorded.run_id}/recordings"
    ).json()
    assert listing["pareto_viewer_url"].endswith("url=" + quote(url, safe=""))
    r = patience.get(url)
    assert r.status_code == 200, r.text
    (tmp_path / "p.rrd").write_bytes(r.content)
    ents = _entities(tmp_path / "p.rrd")
    pts = ents[f"/pareto/runs/{recorded.run_id}"]
    evals = patience.get(
        f"{recording_server.url}/api/runs/{recorded.run_id}/metrics", params={"keys": "eval/reward"}
    ).json()
    n_evals = len(set(evals["series"]["eval/reward"]["step"]))
    assert n_evals >= 2
    # one row per evaluation step; the last row holds every point of the run
    assert pts["rows"] == len(set(_column(pts["batches"], "eval_step"))) == n_evals
    labels = _column(pts["batches"], "Points2D:labels")
    assert labels and "constrained" in str(labels[-1])
    tick_labels = _column(ents["/pareto/axes/x_labels"]["batches"], "Points2D:labels")
    assert len(tick_labels[0]) >= 2  # a readable axis: numbered ticks
