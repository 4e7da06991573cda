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
