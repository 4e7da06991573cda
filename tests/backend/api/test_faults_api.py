"""Status codes and leftovers under faults: a full or read-only disk, deleting runs, a crashing route.

The disk is a real tmpfs of a few MiB (tests/support/fsfaults.py), filled with a filler file or remounted
read-only; SQLite's database lives on it too, PostgreSQL's on its own server.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import uvicorn
from fastapi.testclient import TestClient
from sqlalchemy import update
from support.fsfaults import SmallDisk, small_disk
from support.patience import patient
from support.server import free_port

from backend.main import create_app
from backend.settings import Settings
from storage import models
from storage.migrate import upgrade


@pytest.fixture
def disk(tmp_path: Path) -> Iterator[SmallDisk]:
    with small_disk(tmp_path / "disk") as d:
        yield d


@pytest.fixture
def settings(settings: Settings, disk: SmallDisk, request: pytest.FixtureRequest) -> Settings:
    """The data dir on the small disk, and for SQLite the database file too (except where the
    disk is remounted read-only: an open SQLite file keeps a tmpfs from being remounted)."""
    url = settings.database_url
    if url.startswith("sqlite") and "read_only" not in request.node.name:
        url = f"sqlite:///{disk.path / 'anycost.db'}"
        upgrade(url)
    return settings.model_copy(
        update={"data_dir": disk.path / "data", "database_url": url, "executor": "off"}
    )


def upload(client: TestClient, rid: int, path: str, size: int = 1000) -> httpx.Response:
    return client.post(
        f"/api/runs/{rid}/artifacts", files={"file": ("f", b"x" * size)}, data={"path": path}
    )


def files_of(settings: Settings, rid: int) -> set[str]:
    root = settings.data_dir / "runs" / str(rid)
    return {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}


def points(n: int) -> dict:
    return {"train/loss": {"step": list(range(n)), "value": [0.5] * n}}


def test_a_full_disk_is_507_with_the_reason_and_leaves_no_part_file(
    client: TestClient, disk: SmallDisk, settings: Settings
) -> None:
    rid = client.post("/api/runs", json={}).json()["id"]
    assert upload(client, rid, "kept.bin").status_code == 201
    disk.fill()

    r = upload(client, rid, "ckpt/big.bin", size=256 << 10)
    assert r.status_code == 507, r.text
    assert "no space left" in r.json()["detail"] and "Retry-After" not in r.headers
    assert files_of(settings, rid) == {"kept.bin"}  # no 0-byte .part beside it

    if settings.database_kind == "sqlite":
        r = client.post(f"/api/runs/{rid}/metrics", json=points(50_000))
        assert r.status_code == 507, r.text
        assert "disk is full" in r.json()["detail"] and "Retry-After" not in r.headers

    disk.free()
    assert upload(client, rid, "ckpt/big.bin", size=256 << 10).status_code == 201
    assert client.post(f"/api/runs/{rid}/metrics", json=points(10)).json() == {"written": 10}


def test_a_read_only_data_dir_is_507_and_delete_keeps_the_run_whole(
    client: TestClient, disk: SmallDisk, settings: Settings
) -> None:
    rid = client.post("/api/runs", json={}).json()["id"]
    assert upload(client, rid, "kept.bin").status_code == 201
    disk.read_only()
    try:
        r = upload(client, rid, "new.bin")
        assert r.status_code == 507 and "read-only" in r.json()["detail"], r.text
        r = client.delete(f"/api/runs/{rid}")
        assert r.status_code == 507 and "read-only" in r.json()["detail"], r.text
        # neither the rows nor the files went: the run is as it was
        assert client.get(f"/api/runs/{rid}").status_code == 200
        assert client.get(f"/api/runs/{rid}/files/kept.bin").content == b"x" * 1000
    finally:
        disk.read_only(False)
    assert client.delete(f"/api/runs/{rid}").status_code == 204


def test_delete_removes_the_files_and_refuses_while_a_job_runs(
    client: TestClient, settings: Settings
) -> None:
    rid = client.post("/api/runs", json={}).json()["id"]
    assert upload(client, rid, "a/b/c.bin").status_code == 201
    assert client.delete(f"/api/runs/{rid}").status_code == 204
    runs_dir = settings.data_dir / "runs"
    assert list(runs_dir.iterdir()) == []  # neither runs/<id> nor a .deleting-* leftover

    job = client.post("/api/jobs", json={"config": {"steps": 100}}).json()
    store = client.app.state.store
    with store.write_engine.begin() as conn:
        conn.execute(update(models.Job).where(models.Job.id == job["id"]).values(state="running"))
    assert upload(client, job["run_id"], "log.txt").status_code == 201
    r = client.delete(f"/api/runs/{job['run_id']}")
    assert r.status_code == 409 and "cancel it first" in r.json()["detail"], r.text
    assert files_of(settings, job["run_id"]) == {"log.txt"}


def test_a_deleted_runs_id_and_artifact_ids_are_never_reused(client: TestClient) -> None:
    first = client.post("/api/runs", json={}).json()["id"]
    old = client.post("/api/runs", json={}).json()["id"]
    art = upload(client, old, "old.bin").json()["id"]
    assert client.delete(f"/api/runs/{old}").status_code == 204
    new = client.post("/api/runs", json={}).json()["id"]
    assert new > old > first
    assert client.get(f"/api/runs/{new}/files/old.bin").status_code == 404
    assert upload(client, new, "new.bin").json()["id"] > art


def test_an_unhandled_error_is_a_500_and_the_connection_survives(settings: Settings) -> None:
    app = create_app(settings)

    def boom() -> None:
        raise RuntimeError("a bug")

    app.add_api_route("/api/test-boom", boom)
    app.router.routes.insert(0, app.router.routes.pop())  # before the dashboard's catch-all
    server = uvicorn.Server(
        uvicorn.Config(app, host="127.0.0.1", port=free_port(), log_level="critical")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + patient(30)
        while not server.started:
            assert time.monotonic() < deadline and thread.is_alive(), "server did not start"
            time.sleep(0.05)
        base = f"http://127.0.0.1:{server.config.port}"
        seen: set[tuple] = set()

        def note(response: httpx.Response) -> None:
            stream = response.extensions["network_stream"]
            seen.add(stream.get_extra_info("client_addr"))

        with httpx.Client(base_url=base, event_hooks={"response": [note]}) as c:
            assert c.get("/api/health").status_code == 200
            r = c.get("/api/test-boom")
            assert r.status_code == 500 and r.json() == {"detail": "internal server error"}
            assert "a bug" not in r.text
            assert c.get("/api/health").status_code == 200
        assert len(seen) == 1, seen  # all three on one keep-alive connection
    finally:
        server.should_exit = True
        thread.join(timeout=patient(10))
