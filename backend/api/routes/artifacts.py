"""Artifacts: upload a file into a run's directory, list them, download by id or by path.

Trainer-owned files (what the trainer and the viewer load back: checkpoints, rollout states) are
created over this API only by a trusted writer, so a stranger cannot plant one for a resume or
a viewer to open: with ANYCOST_API_TOKEN set, a request that carried it (the middleware checked
it), and with no token, a client on the server's own machine (a trainer with
--tracking-uri http://127.0.0.1:…). Anyone else gets 422 naming `kind` or `path`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import orjson
from fastapi import APIRouter, File, Form, Request, UploadFile, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse

from backend.api.bounds import IdPath
from backend.api.deps import SettingsDep, StoreDep
from backend.api.errors import field_error
from backend.api.schemas.artifacts import ArtifactPublic, ArtifactsPublic
from storage.limits import json_problem, max_length
from storage.protocol import RUN_ARTIFACTS, RUN_FILE
from storage.series import MAX_STEP

router = APIRouter(tags=["artifacts"])

# What trainer/checkpoint.py, trainer/scene/rollout.py and trainer/viewer/source.py read back.
TRAINER_KINDS = frozenset({"checkpoint", "replay", "rollout-states"})
TRAINER_DIRS = ("checkpoints/",)
TRAINER_SUFFIXES = (".pt", ".pth", ".ckpt", ".pkl", ".pickle", ".npz", ".npy")
LOOPBACK_PEERS = frozenset({"127.0.0.1", "::1", "::ffff:127.0.0.1"})


def _metadata(text: str | None) -> dict[str, Any]:
    if not text:
        return {}
    try:
        value = orjson.loads(text)
    except orjson.JSONDecodeError as e:
        raise RequestValidationError(
            field_error(["body", "metadata"], f"metadata is not valid JSON: {e}", "json_invalid")
        ) from None
    if not isinstance(value, dict):
        raise RequestValidationError(
            field_error(["body", "metadata"], "metadata must be a JSON object", "dict_type")
        )
    if (problem := json_problem(value)) is not None:
        where, why = problem
        raise RequestValidationError(field_error(["body", "metadata", *where], why))
    return value


def _trusted_writer(request: Request, has_token: bool) -> bool:
    peer = request.client.host if request.client else ""
    return has_token or peer in LOOPBACK_PEERS


def _refuse_trainer_files(store: StoreDep, run_id: int, kind: str, relpath: str) -> None:
    """422 if an untrusted upload would create or replace a file the trainer loads back."""
    where = "a trainer-owned file (checkpoints and rollout states come only from trainers"
    hint = "; set ANYCOST_API_TOKEN and send it to upload them from another machine)"
    if kind in TRAINER_KINDS:
        raise RequestValidationError(field_error(
            ["body", "kind"], f"kind: {kind!r} is {where}{hint}"
        ))  # fmt: skip
    rel = store.files.safe_relpath(relpath)  # UnsafePath → 400, as the store would
    held = {a.path for a in store.list_artifacts(run_id) if a.kind in TRAINER_KINDS}
    if rel.startswith(TRAINER_DIRS) or rel.lower().endswith(TRAINER_SUFFIXES) or rel in held:
        raise RequestValidationError(field_error(
            ["body", "path"], f"path: {rel!r} is {where}{hint}"
        ))  # fmt: skip


@router.post(RUN_ARTIFACTS, status_code=status.HTTP_201_CREATED)
def upload_artifact(
    run_id: IdPath,
    request: Request,
    store: StoreDep,
    settings: SettingsDep,
    file: Annotated[UploadFile, File(description="the file's bytes")],
    # No min_length: an HTML form sends an empty field for "not given", which FastAPI reads as
    # absent (the default); the schema says what the server does.
    kind: Annotated[
        str,
        Form(max_length=max_length("artifacts.kind"), description="empty or omitted: file"),
    ] = "file",
    path: Annotated[
        str | None,
        Form(description="relative path in the run's directory; the file name if omitted"),
    ] = None,
    step: Annotated[int | None, Form(ge=0, le=MAX_STEP)] = None,
    metadata: Annotated[str | None, Form(description="a JSON object")] = None,
) -> ArtifactPublic:
    """Store an uploaded file under the run's directory (400 if the path would leave it)."""
    meta = _metadata(metadata)
    relpath = path or file.filename or "upload"
    if not _trusted_writer(request, settings.api_token is not None):
        _refuse_trainer_files(store, run_id, kind, relpath)
    artifact = store.save_artifact(run_id, file.file, relpath, kind, step=step, metadata=meta)
    return ArtifactPublic(**artifact.to_dict())


@router.get(RUN_ARTIFACTS)
def list_artifacts(run_id: IdPath, store: StoreDep, kind: str | None = None) -> ArtifactsPublic:
    """A run's artifacts, sorted by step."""
    data = [ArtifactPublic(**a.to_dict()) for a in store.list_artifacts(run_id, kind=kind)]
    return ArtifactsPublic(data=data)


@router.get(RUN_ARTIFACTS + "/{artifact_id}", response_class=FileResponse)
def download_artifact(run_id: IdPath, artifact_id: IdPath, store: StoreDep) -> FileResponse:
    """Download an artifact by id."""
    artifact = store.get_artifact(run_id, artifact_id)
    return _file(store.artifact_file(run_id, artifact.path))


@router.get(RUN_FILE, response_class=FileResponse)
def download_file(run_id: IdPath, path: str, store: StoreDep) -> FileResponse:
    """Download a file of the run's directory by relative path (400 if it leaves the directory)."""
    return _file(store.artifact_file(run_id, path))


def _file(full: Path) -> FileResponse:
    return FileResponse(full, filename=full.name)
