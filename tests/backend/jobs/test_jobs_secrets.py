"""The database password never shows on a command line: a job's trainer (and its launcher) gets
its PostgreSQL tracking URI by environment, and still writes its metrics there."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from sqlalchemy.engine import make_url
from support.jobs import long_job, wait_state, wait_step

pytestmark = pytest.mark.slow  # the scheduler starts a real trainer process


def test_a_jobs_trainer_gets_the_database_url_by_environment(
    make_client: Callable, pg_url_with_password: str, secret_in_cmdlines: Callable
) -> None:
    password = make_url(pg_url_with_password).password
    client = make_client(database_url=pg_url_with_password, max_jobs=1)
    job = client.post("/api/jobs", json={"config": long_job()}).json()
    running = wait_step(client, job["id"], 50, timeout=150)  # metrics reached PostgreSQL
    assert running["state"] == "running" and running["pid"]
    with open(f"/proc/{running['pid']}/cmdline", "rb") as f:
        assert b"--run-id" in f.read()  # the trainer's own process, still there
    assert secret_in_cmdlines(password) == {}
    client.post(f"/api/jobs/{job['id']}/cancel")
    assert wait_state(client, job["id"], ("cancelled",), timeout=60)["exit_code"] is not None
