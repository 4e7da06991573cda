"""Configs of the right types that cannot work are refused by TrainConfig, the CLI and the API.

Every numeric field has a documented range (Field bounds: in the JSON schema the launch form
reads, and in `anycost train --help`); non-finite numbers are refused instead of being stored as
null (a stored job holding one would fail its own validation).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from pydantic import ValidationError
from support.patience import patient
from support.server import local_client

from backend.main import create_app
from backend.settings import Settings
from storage.migrate import upgrade
from trainer.config import TrainConfig

ABSURD = [
    ("steps", 10**30),
    ("updates_per_step", -1),
    ("retrace_lambda", -3),
    ("learning_starts", -100),
    ("replay_size", 10**12),
    ("policy_hidden", (10**9,)),
    ("actors", 10**6),
    ("seed", 10**20),
    ("gamma", math.nan),
    ("alpha", math.inf),
    ("bound", math.nan),
    ("lambda_min", -math.inf),
]


def test_every_numeric_field_has_a_range_in_the_schema() -> None:
    props = TrainConfig.model_json_schema()["properties"]
    for name in TrainConfig.model_fields:
        prop = props[name]
        main = next((p for p in prop.get("anyOf", [prop]) if p.get("type") != "null"), prop)
        if main.get("type") in ("integer", "number") and name not in ("bound", "target"):
            # bound/target: checked against the task's reward range, which the task decides
            assert {"minimum", "exclusiveMinimum"} & main.keys(), name
            assert {"maximum", "exclusiveMaximum"} & main.keys(), name
    assert props["policy_hidden"]["items"]["maximum"] >= 4096 > 0


@pytest.mark.parametrize(("field", "value"), ABSURD)
def test_absurd_values_are_refused_naming_the_field(field: str, value: object) -> None:
    extra = {"method": "fixed-penalty"} if field == "alpha" else {}
    with pytest.raises(ValidationError) as e:
        TrainConfig.model_validate({field: value, **extra})
    assert e.value.errors()[0]["loc"][:1] == (field,)


@pytest.mark.slow  # `python -m trainer` processes
def test_the_cli_says_one_line_and_exits_2() -> None:
    for args in (["--steps", str(10**30)], ["--updates-per-step", "-1"], ["--gamma", "nan"]):
        proc = subprocess.run(
            [sys.executable, "-m", "trainer", *args],
            capture_output=True,
            text=True,
            timeout=patient(60),
        )
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"error: {args[0]}:"), proc.stderr
    help_text = subprocess.run(
        [sys.executable, "-m", "trainer", "--help"],
        capture_output=True,
        text=True,
        timeout=patient(60),
    ).stdout
    assert "range > 0, ≤ 10000000000" in " ".join(help_text.split())  # --steps


def test_the_api_refuses_them_with_the_field_in_loc(tmp_path) -> None:
    settings = Settings(data_dir=tmp_path / "data", frontend_dist=tmp_path / "dist", executor="off")

    upgrade(settings.database_url)
    with local_client(create_app(settings)) as api:
        for field, value in ABSURD:
            body = {field: list(value) if isinstance(value, tuple) else value}
            if field == "alpha":
                body["method"] = "fixed-penalty"
            # Python's json writes NaN/Infinity, as a careless client would
            r = api.post(
                "/api/jobs",
                content=json.dumps({"config": body}),
                headers={"Content-Type": "application/json"},
            )
            assert r.status_code == 422, (field, r.text)
            assert r.json()["detail"][0]["loc"][:3] == ["body", "config", field], r.text
        assert api.get("/api/jobs").json()["count"] == 0
        for huge in ({"tags": ["t"] * 10_000}, {"tags": ["x" * 1_000_000]}):
            r = api.post("/api/jobs", json={"config": {"steps": 100}, **huge})
            assert r.status_code == 422 and r.json()["detail"][0]["loc"][:2] == ["body", "tags"]


def test_booleans_are_not_numbers() -> None:
    for field in ("steps", "gamma", "eval_max_steps"):
        with pytest.raises(ValidationError) as e:
            TrainConfig.model_validate({field: True})
        assert e.value.errors()[0]["loc"] == (field,)
    assert TrainConfig.model_validate({"record_rollouts": True}).record_rollouts


def test_a_bound_slack_without_a_learned_lambda_is_refused_naming_the_field() -> None:
    with pytest.raises(ValidationError, match="bound_slack: only the constrained methods"):
        TrainConfig(method="unconstrained", bound_slack=1.0)
    assert TrainConfig(method="constrained", bound_slack=1.0).bound_slack == 1.0
    with pytest.raises(ValidationError, match="bound_slack_after: needs bound_slack"):
        TrainConfig(method="constrained", bound_slack_after=50_000)


def test_the_state_bound_applies_from_its_env_step_on() -> None:
    cfg = TrainConfig(method="constrained", bound_slack=0.5, bound_slack_after=50_000)
    assert [cfg.bound_slack_at(n) for n in (0, 49_999, 50_000, 90_000)] == [None, None, 0.5, 0.5]
