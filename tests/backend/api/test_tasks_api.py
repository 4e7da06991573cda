"""GET /api/tasks lists the trainer's task registry with what the dashboard needs to label it."""

from __future__ import annotations

from fastapi.testclient import TestClient

from trainer.task_specs import TASK_SPECS


def test_tasks_lists_every_spec_with_units(client: TestClient) -> None:
    body = client.get("/api/tasks").json()
    by_name = {t["name"]: t for t in body["data"]}
    assert set(by_name) == set(TASK_SPECS) and body["count"] == len(TASK_SPECS)
    cheetah = by_name["cheetah-velocity"]
    assert cheetah["velocity_task"] is True and cheetah["reward_unit"] == "m/s"
    assert by_name["cartpole-swingup"]["velocity_task"] is False


def test_each_task_carries_its_preset(client: TestClient) -> None:
    # what an empty launch-form field trains with: the preset, not the config's base default
    by_name = {t["name"]: t for t in client.get("/api/tasks").json()["data"]}
    cartpole = by_name["cartpole-swingup"]["preset"]
    assert cartpole["policy_lr"] == 3e-4 and cartpole["critic_lr"] == 1e-3
    assert cartpole["policy_lr_kl_adapt"] is True
    assert "grad_clip" not in cartpole  # the config's own default serves every task
