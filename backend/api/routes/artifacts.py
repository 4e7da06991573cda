"""Artifacts: upload a file into a run's directory, list them, download by id or by path."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import orjson
from fastapi import APIRouter, File, Form, UploadFile, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse

from backend.bounds import IdPath
from backend.deps import StoreDep
from backend.errors import field_error
from backend.schemas import ArtifactPublic, ArtifactsPublic
from storage import models
from storage.limits import json_problem, max_length
from storage.series import MAX_STEP

router = APIRouter(prefix="/runs/{run_id}", tags=["artifacts"])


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


@router.post("/artifacts", status_code=status.HTTP_201_CREATED)
def upload_artifact(
    run_id: IdPath,
    store: StoreDep,
    file: Annotated[UploadFile, File(description="the file's bytes")],
    kind: Annotated[str, Form(min_length=1, max_length=max_length(models.Artifact.kind))] = "file",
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
    artifact = store.save_artifact(run_id, file.file, relpath, kind, step=step, metadata=meta)
    return ArtifactPublic(**artifact.to_dict())


@router.get("/artifacts")
def list_artifacts(run_id: IdPath, store: StoreDep, kind: str | None = None) -> ArtifactsPublic:
    """A run's artifacts, sorted by step."""
    data = [ArtifactPublic(**a.to_dict()) for a in store.list_artifacts(run_id, kind=kind)]
    return ArtifactsPublic(data=data)


@router.get("/artifacts/{artifact_id}", response_class=FileResponse)
def download_artifact(run_id: IdPath, artifact_id: IdPath, store: StoreDep) -> FileResponse:
    """Download an artifact by id."""
    artifact = store.get_artifact(run_id, artifact_id)
    return _file(store.artifact_file(run_id, artifact.path))


@router.get("/files/{path:path}", response_class=FileResponse)
def download_file(run_id: IdPath, path: str, store: StoreDep) -> FileResponse:
    """Download a file of the run's directory by relative path (400 if it leaves the directory)."""
    return _file(store.artifact_file(run_id, path))


def _file(full: Path) -> FileResponse:
    return FileResponse(full, filename=full.name)
