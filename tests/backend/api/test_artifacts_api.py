"""Artifacts over HTTP: upload, list, download by id and path; no path leaves the run's dir."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fastapi.testclient import TestClient

MakeRun = Callable[..., dict[str, Any]]


def upload(client: TestClient, rid: int, content: bytes, **form: Any):
    return client.post(
        f"/api/runs/{rid}/artifacts", files={"file": ("ckpt.pt", content)}, data=form
    )


def test_upload_list_download(client: TestClient, make_run: MakeRun, settings) -> None:
    rid = make_run()["id"]
    r = upload(client, rid, b"\x00weights" * 100, kind="checkpoint", step="1000",
               path="checkpoints/step_1000.pt", metadata='{"reward": 0.91}')  # fmt: skip
    assert r.status_code == 201, r.text
    art = r.json()
    assert art["path"] == "checkpoints/step_1000.pt" and art["size"] == 800
    assert art["metadata"] == {"reward": 0.91} and art["step"] == 1000
    assert (settings.data_dir / "runs" / str(rid) / "checkpoints" / "step_1000.pt").is_file()
    upload(client, rid, b"early", kind="checkpoint", step="10", path="checkpoints/step_10.pt")
    upload(client, rid, b"{}", kind="heatmap", path="heatmaps/lambda.json")

    listed = client.get(f"/api/runs/{rid}/artifacts", params={"kind": "checkpoint"}).json()["data"]
    assert [a["step"] for a in listed] == [10, 1000]
    assert len(client.get(f"/api/runs/{rid}/artifacts").json()["data"]) == 3

    by_id = client.get(f"/api/runs/{rid}/artifacts/{art['id']}")
    assert by_id.status_code == 200 and by_id.content == b"\x00weights" * 100
    by_path = client.get(f"/api/runs/{rid}/files/heatmaps/lambda.json")
    assert by_path.status_code == 200 and by_path.content == b"{}"


def test_default_path_is_the_file_name(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    assert upload(client, rid, b"x").json()["path"] == "ckpt.pt"


def test_paths_that_leave_the_run_dir_are_400(
    client: TestClient, make_run: MakeRun, settings
) -> None:
    rid = make_run()["id"]
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    (settings.data_dir / "secret.txt").write_text("do not serve")
    for bad in ["../secret.txt", "a/../../secret.txt", "/etc/passwd"]:
        r = upload(client, rid, b"x", path=bad)
        assert r.status_code == 400, (bad, r.text)
    for bad in ["..%2F..%2Fsecret.txt", "sub/..%2F..%2F..%2Fsecret.txt"]:
        r = client.get(f"/api/runs/{rid}/files/{bad}")
        assert r.status_code == 400, (bad, r.text)
        assert "do not serve" not in r.text


def test_unknown_run_or_artifact_is_404(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    assert upload(client, 999, b"x").status_code == 404
    assert client.get(f"/api/runs/{rid}/artifacts/77").status_code == 404
    assert client.get(f"/api/runs/{rid}/files/missing.pt").status_code == 404
    assert client.get("/api/runs/999/artifacts").status_code == 404


def test_bad_metadata_and_step_name_the_field(client: TestClient, make_run: MakeRun) -> None:
    rid = make_run()["id"]
    r = upload(client, rid, b"x", metadata="{oops")
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "metadata"]
    r = upload(client, rid, b"x", metadata="[1, 2]")
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "metadata"]
    r = upload(client, rid, b"x", step="ten")
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "step"]
    assert client.get(f"/api/runs/{rid}/artifacts").json()["data"] == []
