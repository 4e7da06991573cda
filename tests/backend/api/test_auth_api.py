"""ANYCOST_API_TOKEN and ANYCOST_AUTH: with a token set, writes need it, and with ANYCOST_AUTH=all
(the default then) reads under /api need it too; health and the dashboard's files stay open; the
OpenAPI document declares exactly that."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import httpx
import pytest
from fastapi.testclient import TestClient
from support.patience import patient
from support.server import ServerProcess, local_client

from backend.main import create_app
from backend.settings import Settings

TOKEN = "s3cret-token"
GOOD = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture
def guarded(
    settings: Settings, monkeypatch: pytest.MonkeyPatch
) -> Iterator[Callable[..., TestClient]]:
    """Factory: a client of a server with the token set (through the environment, as a user
    would), and ANYCOST_AUTH as given (None: its default)."""
    opened: list[TestClient] = []

    def make(auth: str | None = None) -> TestClient:
        monkeypatch.setenv("ANYCOST_API_TOKEN", TOKEN)
        if auth is None:
            monkeypatch.delenv("ANYCOST_AUTH", raising=False)
        else:
            monkeypatch.setenv("ANYCOST_AUTH", auth)
        s = Settings(
            database_url=settings.database_url,
            data_dir=settings.data_dir,
            frontend_dist=settings.frontend_dist,
        )
        assert s.api_token == TOKEN
        c = local_client(create_app(s))
        c.__enter__()
        opened.append(c)
        return c

    yield make
    for c in opened:
        c.__exit__(None, None, None)


def _read_paths(rid: int) -> tuple[str, ...]:
    return (
        "/api/runs", f"/api/runs/{rid}", f"/api/runs/{rid}/metrics", "/api/runs.csv",
        f"/api/runs/{rid}/artifacts", f"/api/runs/{rid}/files/notes.txt", "/api/experiments",
        "/api/jobs", "/api/viewers", f"/api/rerun/runs/{rid}/recordings",
    )  # fmt: skip


def _seed(c: TestClient) -> int:
    rid = c.post("/api/runs", json={"name": "r"}, headers=GOOD).json()["id"]
    r = c.post(f"/api/runs/{rid}/artifacts", files={"file": ("notes.txt", b"hi")}, headers=GOOD)
    assert r.status_code == 201, r.text
    return rid


@pytest.mark.parametrize("auth", [None, "writes", "all"])
def test_writes_need_the_token(guarded, auth: str | None) -> None:
    c = guarded(auth)
    for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": f"Basic {TOKEN}"}):
        r = c.post("/api/runs", json={}, headers=headers)
        assert r.status_code == 401, headers
        assert "token" in r.json()["detail"]
        assert r.headers["www-authenticate"] == "Bearer"
    r = c.post("/api/runs", json={"name": "ok"}, headers=GOOD)
    assert r.status_code == 201
    rid = r.json()["id"]
    metrics = {"k": {"step": [1], "value": [1.0]}}
    assert c.post(f"/api/runs/{rid}/metrics", json=metrics).status_code == 401
    assert c.patch(f"/api/runs/{rid}", json={"notes": "x"}).status_code == 401
    assert c.delete(f"/api/runs/{rid}").status_code == 401
    assert c.post(f"/api/runs/{rid}/metrics", json=metrics, headers=GOOD).status_code == 200


@pytest.mark.parametrize("auth", [None, "all"])
def test_with_auth_all_reads_need_the_token_too(guarded, auth: str | None) -> None:
    c = guarded(auth)  # a token and no ANYCOST_AUTH means all
    rid = _seed(c)
    for path in _read_paths(rid):
        r = c.get(path)
        assert r.status_code == 401, path
        assert "requests under /api need" in r.json()["detail"]
        assert c.get(path, headers=GOOD).status_code == 200, path
    # liveness probes, the docs and the dashboard's page answer without it
    for path in ("/api/health", "/docs", "/openapi.json", "/"):
        assert c.get(path).status_code == 200, path


def test_with_auth_writes_reads_stay_open(guarded) -> None:
    c = guarded("writes")
    rid = _seed(c)
    for path in (*_read_paths(rid), "/api/health", "/docs"):
        assert c.get(path).status_code == 200, path


@pytest.mark.slow  # a real `anycost serve`
def test_live_stream_needs_the_token_with_auth_all(tmp_path) -> None:
    """SSE goes through the same check (a real server: the stream never ends by itself)."""
    server = ServerProcess.start(tmp_path / "data", env={"ANYCOST_API_TOKEN": TOKEN}, timeout=30)
    try:
        assert httpx.get(f"{server.url}/api/stream", timeout=patient(10)).status_code == 401
        with httpx.stream(
            "GET", f"{server.url}/api/stream", headers=GOOD, timeout=patient(10)
        ) as r:
            assert r.status_code == 200
            assert r.headers["content-type"].startswith("text/event-stream")
    finally:
        server.stop()


def test_openapi_declares_what_is_enforced(guarded, client: TestClient) -> None:
    def secured(c: TestClient) -> dict[tuple[str, str], bool]:
        doc = c.get("/openapi.json").json()
        return {
            (method.upper(), path): "security" in op
            for path, ops in doc["paths"].items()
            for method, op in ops.items()
        }

    for auth in ("writes", "all"):
        ops = secured(guarded(auth))
        assert ops[("GET", "/api/health")] is False
        assert ops[("POST", "/api/runs")] and ops[("DELETE", "/api/runs/{run_id}")]
        assert ops[("GET", "/api/runs")] is (auth == "all")
        assert ops[("GET", "/api/runs/{run_id}/stream")] is (auth == "all")
        # open: health, and the sign-in that exchanges the token for a session cookie
        assert not any(ops[(m, "/api/session")] for m in ("GET", "POST", "DELETE"))
        open_paths = ("/api/health", "/api/session")
        guarded_ops = {k: v for k, v in ops.items() if k[1] not in open_paths}
        reads = [v for (m, p), v in guarded_ops.items() if m == "GET"]
        assert all(reads) if auth == "all" else not any(reads)
        writes = [v for (m, _), v in guarded_ops.items() if m in ("POST", "PATCH", "DELETE")]
        assert writes and all(writes)
    assert not any(secured(client).values())  # no token: nothing to declare


def test_no_token_configured_means_open_writes(client: TestClient) -> None:
    assert client.post("/api/runs", json={}).status_code == 201


# ---- the dashboard's sign-in: POST /api/session sets a cookie every page request carries -------

COOKIE = "anycost_session_default"  # TestClient's Host has no port


def test_signing_in_gives_a_cookie_that_opens_the_api_and_signing_out_ends_it(guarded) -> None:
    c = guarded()
    assert c.get("/api/session").json() == {"required": True, "signed_in": False}
    assert c.get("/api/runs").status_code == 401
    wrong = c.post("/api/session", json={"token": "guess"})
    assert wrong.status_code == 401 and wrong.json()["detail"][0]["loc"] == ["body", "token"]
    assert COOKIE not in c.cookies
    assert c.post("/api/session", json={}).status_code == 422  # the field is named

    right = c.post("/api/session", json={"token": TOKEN})
    assert right.status_code == 204
    cookie = right.headers["set-cookie"]
    assert cookie.startswith(f"{COOKIE}=") and "HttpOnly" in cookie
    assert "SameSite=strict" in cookie and "Max-Age" not in cookie
    assert TOKEN not in cookie  # a random session id, not the token
    assert c.get("/api/session").json() == {"required": True, "signed_in": True}
    assert c.get("/api/runs").status_code == 200  # reads and writes, by the cookie alone
    assert c.post("/api/runs", json={"name": "from the dashboard"}).status_code == 201

    sid = c.cookies[COOKIE]
    assert c.delete("/api/session").status_code == 204
    assert c.get("/api/runs").status_code == 401
    assert c.get("/api/session").json()["signed_in"] is False
    c.cookies.set(COOKIE, sid)  # a copy of the cookie kept from before signing out
    assert c.get("/api/runs").status_code == 401  # the server forgot the session


def test_another_apps_odd_cookie_does_not_sign_the_dashboard_out(guarded) -> None:
    c = guarded()
    c.post("/api/session", json={"token": TOKEN})
    sid = c.cookies[COOKIE]
    c.cookies.clear()
    jar = f'g_state={{"i_l":0}}; other=a b; {COOKIE}={sid}'  # what localhost's jar can hold
    assert c.get("/api/runs", headers={"Cookie": jar}).status_code == 200


def test_another_sites_page_cannot_sign_in_and_a_forged_cookie_opens_nothing(guarded) -> None:
    c = guarded()
    r = c.post("/api/session", json={"token": TOKEN}, headers={"Origin": "https://evil.example"})
    assert r.status_code == 403 and "set-cookie" not in r.headers
    c.cookies.set(COOKIE, TOKEN)  # the token itself is not a session
    assert c.get("/api/runs").status_code == 401
    c.cookies.set(COOKIE, "x" * 43)
    assert c.get("/api/runs").status_code == 401


def test_with_auth_writes_an_anonymous_reader_is_not_signed_in(guarded) -> None:
    c = guarded("writes")
    assert c.get("/api/runs").status_code == 200  # reads are open
    assert c.get("/api/session").json() == {"required": True, "signed_in": False}


def test_without_a_token_there_is_nothing_to_sign_in_to(client: TestClient) -> None:
    assert client.get("/api/session").json() == {"required": False, "signed_in": True}
    assert client.post("/api/session", json={"token": "any"}).status_code == 204
