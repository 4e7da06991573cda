"""Bad job configs and sweeps are 422s that name the field and what is allowed; nothing is queued.

These run with the executor off: they are about what the API accepts, not about running it.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest
from fastapi.testclient import TestClient
from support.jobs import tiny


@pytest.fixture
def api(make_client: Callable[..., TestClient]) -> TestClient:
    return make_client(executor="off")


def _errors(r) -> dict[str, str]:
    assert r.status_code == 422, r.text
    return {".".join(map(str, d["loc"])): d["msg"] for d in r.json()["detail"]}


@pytest.mark.parametrize(
    ("config", "field", "mentions"),
    [
        ({"task": "pendulum"}, "body.config.task", "cartpole-swingup"),
        ({"method": "magic"}, "body.config.method", "fixed-penalty"),
        ({"steps": -5}, "body.config.steps", "> 0"),
        ({"bound": 1.5}, "body.config.bound", "[0.0, 1.0]"),
        ({"method": "fixed-penalty"}, "body.config.alpha", "penalty weight"),
        ({"target": 0.3}, "body.config.target", "not a velocity task"),
        ({"device": "tpu"}, "body.config.device", "cuda"),
        ({"learning_rate": 0.1}, "body.config.learning_rate", "policy_lr"),
        ({"steps": "many"}, "body.config.steps", "integer"),
    ],
)
def test_bad_config_is_422_naming_the_field(
    api: TestClient, config: dict, field: str, mentions: str
) -> None:
    errors = _errors(api.post("/api/jobs", json={"config": config}))
    assert field in errors, errors
    assert mentions in errors[field]
    assert api.get("/api/jobs").json()["count"] == 0
    assert api.get("/api/runs").json()["count"] == 0


def test_good_config_is_queued_with_its_run_and_preset_values(api: TestClient) -> None:
    r = api.post("/api/jobs", json={"config": tiny(seed=3), "experiment": "e1", "priority": 2})
    assert r.status_code == 201, r.text
    job = r.json()
    assert job["state"] == "queued" and job["attempts"] == 0 and job["priority"] == 2
    run = api.get(f"/api/runs/{job['run_id']}").json()
    assert run["status"] == "queued" and run["seed"] == 3 and run["task"] == "cartpole-swingup"
    # the stored config is complete: the task preset (Table IV) and the default bound filled in
    assert job["config"]["bound"] == 0.9 and job["config"]["critic_hidden"] == [200, 200]
    assert job["progress"] == {
        "steps_done": 0, "steps_total": 300, "fraction": 0.0, "steps_per_s": None, "eta_s": None,
    }  # fmt: skip
    assert api.get("/api/jobs/schema").json()["properties"]["task"]


def test_unknown_job_is_404_and_bad_filter_is_422(api: TestClient) -> None:
    assert api.get("/api/jobs/99").status_code == 404
    assert api.post("/api/jobs/99/cancel").status_code == 404
    errors = _errors(api.get("/api/jobs?state=sleeping"))
    assert "queued" in errors["query.state"]


def test_sweep_drops_inapplicable_and_repeated_combinations(api: TestClient) -> None:
    grid = {
        "method": ["constrained", "fixed-penalty"],
        "alpha": [3e-3, 1e-3, 3e-4, 1e-4],
        "target": [0.2],  # cartpole has no target velocity: dropped, not an error
        "seed": [0, 1],
    }
    r = api.post("/api/sweeps", json={"base": tiny(), "grid": grid, "name": "alpha-vs-lambda"})
    assert r.status_code == 201, r.text
    sweep = r.json()
    # constrained ignores α: one job per seed; fixed-penalty: one per (α, seed)
    assert len(sweep["jobs"]) == 2 + 4 * 2
    assert sweep["dropped"] == 16 - 10
    assert sweep["states"] == {"queued": 10}
    configs = [api.get(f"/api/jobs/{j['id']}").json()["config"] for j in sweep["jobs"]]
    keys = {(c["method"], c["alpha"], c["seed"]) for c in configs}
    assert len(keys) == 10
    assert all(c["alpha"] is None for c in configs if c["method"] == "constrained")
    assert all(c["target"] is None for c in configs)
    # all in one experiment, all findable by sweep
    assert len({c["experiment_id"] for c in [api.get(f"/api/jobs/{j['id']}").json() for j in sweep["jobs"]]}) == 1  # fmt: skip
    assert api.get(f"/api/jobs?sweep_id={sweep['id']}").json()["count"] == 10


def test_sweep_with_an_impossible_combination_is_422_and_queues_nothing(api: TestClient) -> None:
    grid = {"method": ["constrained", "fixed-penalty"], "seed": [0]}  # fixed-penalty needs α
    errors = _errors(api.post("/api/sweeps", json={"base": tiny(), "grid": grid}))
    assert any(k.startswith("body.base.alpha") or k == "body.grid.alpha" for k in errors), errors
    assert "fixed-penalty" in " ".join(errors.values())
    errors = _errors(api.post("/api/sweeps", json={"grid": {"gamma_ray": [1]}}))
    assert "policy_lr" in errors["body.grid.gamma_ray"]
    errors = _errors(api.post("/api/sweeps", json={"preset": "table-9"}))
    assert "table-1" in errors["body.preset"]
    assert api.get("/api/jobs").json()["count"] == 0


@pytest.mark.parametrize(
    ("preset", "jobs", "methods"),
    [
        # 3 tasks × (constrained, unconstrained, original) × 2 seeds
        ("table-1", 18, {"constrained", "unconstrained", "original"}),
        # 5 targets × (4 α clipped + constrained) + 4 α unbounded (target unused), × 2 seeds
        ("table-2", 2 * (5 * 5 + 4), {"clipped-penalty", "fixed-penalty", "constrained"}),
        # conditional on z: 4 α + constrained, × 2 seeds
        ("table-3", 2 * 5, {"clipped-penalty", "constrained"}),
    ],
)
def test_presets_lay_out_the_papers_tables(
    api: TestClient, preset: str, jobs: int, methods: set[str]
) -> None:
    r = api.post("/api/sweeps", json={"preset": preset, "seeds": 2, "base": {"steps": 1000}})
    assert r.status_code == 201, r.text
    sweep = r.json()
    assert len(sweep["jobs"]) == jobs
    configs = [api.get(f"/api/jobs/{j['id']}").json()["config"] for j in sweep["jobs"]]
    assert {c["method"] for c in configs} == methods
    assert {c["steps"] for c in configs} == {1000}
    assert {c["seed"] for c in configs} == {0, 1}
    if preset == "table-3":
        assert all(c["target_range"] is not None for c in configs)
    got = api.get(f"/api/sweeps/{sweep['id']}").json()
    assert got["progress"]["steps_total"] == 1000 * jobs
    names = [p["name"] for p in api.get("/api/sweeps/presets").json()]
    assert names == ["table-1", "table-2", "table-3"]


@pytest.mark.parametrize("task", ["cartpole-swingup", "cheetah-velocity"])
def test_every_field_of_a_stored_job_config_reaches_the_trainer_as_it_was(task: str) -> None:
    """A job's config holds every field (empty tuples too); its command line must parse back to
    the same config, or the trainer dies on its first argument."""
    from backend.jobs.command import config_args
    from trainer.cli import parse_config
    from trainer.config import TrainConfig

    cfg = TrainConfig(task=task, method="constrained")
    parsed, _ = parse_config(config_args(cfg.model_dump(mode="json")))
    assert parsed == cfg


def test_jobs_of_a_page_of_runs(api: TestClient) -> None:
    """The runs table asks for the jobs of its page's runs (not the newest 1000 of the lab)."""
    made = [api.post("/api/jobs", json={"config": tiny(seed=s)}).json() for s in range(3)]
    wanted = [made[0]["run_id"], made[2]["run_id"]]
    got = api.get("/api/jobs", params={"run_ids": ",".join(map(str, wanted))}).json()
    assert sorted(j["run_id"] for j in got["data"]) == sorted(wanted) and got["count"] == 2
    assert "query.run_ids" in _errors(api.get("/api/jobs", params={"run_ids": "1,x"}))
