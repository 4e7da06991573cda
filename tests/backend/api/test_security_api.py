"""What a hostile web page could send is refused before any route runs: a Host header that is not
this server's (DNS rebinding: 400), a state-changing request a browser sends without a CORS
preflight (form posts, text/plain, multipart or bodyless fetches without X-Anycost-Client: 403),
and a write from another Origin (403). First-party clients keep working."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest
from fastapi.testclient import TestClient
from support.server import CLIENT_HEADERS, ServerProcess

from backend.main import create_app
from backend.settings import Settings


def _bare(settings: Settings, **overrides: object) -> TestClient:
    """A client that sends only what a browser's simple request would: no X-Anycost-Client."""
    s = settings.model_copy(update=overrides) if overrides else settings
    return TestClient(create_app(s), base_url="http://127.0.0.1")


@pytest.fixture
def bare(settings: Settings) -> Iterator[TestClient]:
    with _bare(settings) as c:
        yield c


def _runs(c: TestClient) -> int:
    return c.get("/api/runs").json()["count"]


def test_foreign_host_headers_are_refused(bare: TestClient) -> None:
    for host in ("evil.example", "evil.example:8000", "127.0.0.1.evil.example", "", "0.0.0.0"):
        r = bare.get("/api/runs", headers={"Host": host})
        assert r.status_code == 400, host
        assert "ANYCOST_ALLOWED_HOSTS" in r.json()["detail"]
    assert bare.get("/", headers={"Host": "evil.example"}).status_code == 400  # the page too
    for host in ("localhost:8000", "LOCALHOST", "127.0.0.1", "[::1]:8000", "localhost."):
        assert bare.get("/api/runs", headers={"Host": host}).status_code == 200, host


def test_allowed_hosts_setting_and_a_specific_bind_host(settings: Settings) -> None:
    with _bare(settings, allowed_hosts="lab.example, Other.example:9") as c:
        assert c.get("/api/health", headers={"Host": "lab.example:8000"}).status_code == 200
        assert c.get("/api/health", headers={"Host": "other.example"}).status_code == 200
        assert c.get("/api/health", headers={"Host": "evil.example"}).status_code == 400
    with _bare(settings, allowed_hosts="*") as c:
        assert c.get("/api/health", headers={"Host": "anything.example"}).status_code == 200
    with _bare(settings, host="10.1.2.3") as c:  # the address it binds answers as itself
        assert c.get("/api/health", headers={"Host": "10.1.2.3:8000"}).status_code == 200
    with _bare(settings, host="0.0.0.0") as c:  # "every interface" names no host
        assert c.get("/api/health", headers={"Host": "192.168.1.9:8000"}).status_code == 400


def test_simple_cross_site_writes_are_refused(bare: TestClient) -> None:
    rid = bare.post("/api/runs", json={"name": "target"}).json()["id"]  # JSON: not "simple"
    simple = [
        ("POST", "/api/runs", {"content": b'{"name": "x"}', "headers": {"Content-Type": "text/plain"}}),
        ("POST", "/api/runs", {"data": {"name": "x"}}),  # an HTML form
        ("POST", f"/api/runs/{rid}/artifacts", {"files": {"file": ("step_1.pt", b"pickle")},
                                                "data": {"kind": "checkpoint"}}),
        ("POST", "/api/viewers", {"content": b'{"run_id": 1}', "headers": {"Content-Type": "text/plain"}}),
        ("POST", "/api/jobs/1/retry", {}),
        ("POST", "/api/jobs/1/cancel", {}),
        ("DELETE", f"/api/runs/{rid}", {}),
        ("PATCH", f"/api/runs/{rid}", {"content": b'{"notes": "x"}'}),
    ]  # fmt: skip
    for method, path, kw in simple:
        r = bare.request(method, path, **kw)
        assert r.status_code == 403, (method, path, r.text)
        assert "X-Anycost-Client" in r.json()["detail"]
    assert _runs(bare) == 1 and bare.get(f"/api/runs/{rid}/artifacts").json()["data"] == []
    assert bare.get(f"/api/runs/{rid}").json()["notes"] in (None, "")


def test_first_party_writes_pass(bare: TestClient) -> None:
    rid = bare.post("/api/runs", json={"name": "ok"}).json()["id"]
    up = bare.post(f"/api/runs/{rid}/artifacts", files={"file": ("notes.txt", b"hi")},
                   headers=CLIENT_HEADERS)  # fmt: skip
    assert up.status_code == 201, up.text
    ct = {"Content-Type": "application/json; charset=utf-8"}
    assert bare.patch(f"/api/runs/{rid}", content=b'{"notes": "n"}', headers=ct).status_code == 200
    assert bare.post("/api/jobs/999/cancel", headers=CLIENT_HEADERS).status_code == 404
    assert bare.delete(f"/api/runs/{rid}", headers=CLIENT_HEADERS).status_code == 204


def test_writes_from_another_origin_are_refused(bare: TestClient, settings: Settings) -> None:
    for origin in ("http://evil.example", "null", "http://127.0.0.1:9999", "file://"):
        r = bare.post("/api/runs", json={"name": "x"}, headers={"Origin": origin})
        assert r.status_code == 403, origin
        assert "Origin" in r.json()["detail"]
    assert _runs(bare) == 0
    # the dashboard's own page (same scheme://host:port as the Host header) may write
    same = {"Origin": "http://localhost:8000", "Host": "localhost:8000"}
    assert bare.post("/api/runs", json={}, headers=same).status_code == 201
    own = {"Origin": "http://127.0.0.1"}
    assert bare.post("/api/runs", json={}, headers=own).status_code == 201
    with _bare(settings, allowed_origins="https://lab.example:8443") as c:
        r = c.post("/api/runs", json={}, headers={"Origin": "https://lab.example:8443"})
        assert r.status_code == 201
    # reads are not refused by Origin (the browser keeps a foreign page from reading them)
    assert bare.get("/api/runs", headers={"Origin": "http://evil.example"}).status_code == 200


@pytest.mark.slow  # a real `anycost serve`
def test_a_real_server_answers_loopback_names_only(live_server: ServerProcess) -> None:
    port = live_server.port
    for host in (f"127.0.0.1:{port}", f"localhost:{port}"):
        assert httpx.get(f"{live_server.url}/api/health", headers={"Host": host}).status_code == 200
    rebound = httpx.get(f"{live_server.url}/api/runs", headers={"Host": f"evil.example:{port}"})
    assert rebound.status_code == 400
    blind = httpx.post(f"{live_server.url}/api/runs", content=b"{}",
                       headers={"Content-Type": "text/plain"})  # fmt: skip
    assert blind.status_code == 403


# ---- trainer-owned files: only trusted writers create them over the API ---------------------


def _remote(settings: Settings, **overrides: object) -> TestClient:
    """A first-party client on another machine (peer 192.0.2.7)."""
    s = settings.model_copy(update=overrides) if overrides else settings
    return TestClient(create_app(s), base_url="http://127.0.0.1", headers=CLIENT_HEADERS,
                      client=("192.0.2.7", 50000))  # fmt: skip


def _upload(c: TestClient, rid: int, name: str, **form: str):
    return c.post(f"/api/runs/{rid}/artifacts", files={"file": (name, b"\x80\x04pickle")},
                  data=form)  # fmt: skip


def test_a_remote_client_without_token_cannot_plant_trainer_files(
    settings: Settings, client: TestClient
) -> None:
    rid = client.post("/api/runs", json={}).json()["id"]
    # the trainer on this machine (loopback) stores its checkpoint and rollout states
    assert _upload(client, rid, "c.pt", kind="checkpoint", path="checkpoints/step_9.pt").status_code == 201  # fmt: skip
    assert _upload(client, rid, "r.npz", kind="rollout-states", path="rerun/r_9.npz").status_code == 201  # fmt: skip
    with _remote(settings) as remote:
        refused = [
            ({"kind": "checkpoint", "path": "weights.bin"}, "kind"),
            ({"kind": "rollout-states", "path": "states.bin"}, "kind"),
            ({"kind": "replay", "path": "replay.bin"}, "kind"),  # the replay a resume reads
            ({"kind": "file", "path": "checkpoints/step_10.pt"}, "path"),
            ({"kind": "file", "path": "./checkpoints/x"}, "path"),
            ({"kind": "file", "path": "model.PT"}, "path"),
            ({"kind": "file", "path": "extra/data.npz"}, "path"),
            ({"kind": "file", "path": "rerun/r_9.npz"}, "path"),  # replacing the trainer's file
            ({"kind": "file"}, "path"),  # the path comes from the file's name: evil.pkl
        ]
        for form, field in refused:
            r = _upload(remote, rid, "evil.pkl", **form)
            assert r.status_code == 422, (form, r.text)
            (err,) = r.json()["detail"]
            assert err["loc"] == ["body", field] and "trainer-owned" in err["msg"], form
        assert (
            _upload(remote, rid, "notes.txt", kind="note").status_code == 201
        )  # other files: fine
    arts = {a["path"]: a["kind"] for a in client.get(f"/api/runs/{rid}/artifacts").json()["data"]}
    assert arts == {"checkpoints/step_9.pt": "checkpoint", "rerun/r_9.npz": "rollout-states",
                    "notes.txt": "note"}  # fmt: skip


def test_with_a_token_an_authenticated_remote_trainer_may_upload_checkpoints(
    settings: Settings,
) -> None:
    with _remote(settings, api_token="t0k", auth="writes") as remote:
        good = {"Authorization": "Bearer t0k"}
        rid = remote.post("/api/runs", json={}, headers=good).json()["id"]
        r = remote.post(f"/api/runs/{rid}/artifacts", headers=good,
                        files={"file": ("c.pt", b"w")}, data={"kind": "checkpoint"})  # fmt: skip
        assert r.status_code == 201, r.text
