"""Viewers: start a viser viewer for a run (replay or live), list them, stop one."""

from __future__ import annotations

import threading
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Request, Response, status
from fastapi.exceptions import RequestValidationError

from backend.api.bounds import IdPath
from backend.api.deps import StoreDep
from backend.api.errors import field_error
from backend.api.schemas.viewers import ViewerCreate, ViewerPublic, ViewersPublic
from backend.services.viewers import TooManyViewers, ViewerFailed, ViewerManager
from storage import Store

ROLLOUT_KIND = "rollout-states"  # trainer/scene/rollout.py's ARTIFACT_KIND (torch-free here)

router = APIRouter(prefix="/viewers", tags=["viewers"])
_manager_lock = threading.Lock()


def get_viewers(request: Request) -> ViewerManager:
    """One manager per app, made on first use (the app's lifespan does not know viewers)."""
    state = request.app.state
    with _manager_lock:
        if getattr(state, "viewers", None) is None:
            state.viewers = ViewerManager(state.settings)
        return state.viewers


ViewersDep = Annotated[ViewerManager, Depends(get_viewers)]


def _rollout_artifact(store: Store, run_id: int, given: str) -> str:
    """The path of the run's rollout-states artifact named by path or id; 422 otherwise.

    Only the run's own artifacts: a server path is never opened, and the answer is the same
    whether or not such a file exists (no oracle for the server's files).
    """
    for a in store.list_artifacts(run_id, kind=ROLLOUT_KIND):
        if given in (a.path, str(a.id)):
            return a.path
    raise RequestValidationError(field_error(
        ["body", "rollout"],
        f"rollout: {given!r} is not a {ROLLOUT_KIND} artifact of run {run_id} (its path or id, "
        f"as GET /api/runs/{run_id}/artifacts?kind={ROLLOUT_KIND} lists them)",
    ))  # fmt: skip


@router.post("", status_code=status.HTTP_201_CREATED)
def start_viewer(body: ViewerCreate, store: StoreDep, viewers: ViewersDep) -> ViewerPublic:
    """Start a viewer on a free loopback port; returns once it serves (404: unknown run)."""
    store.get_run(body.run_id)  # NotFound → 404
    rollout = _rollout_artifact(store, body.run_id, body.rollout) if body.rollout else None
    try:
        viewer = viewers.start(body.run_id, body.mode, rollout)
    except TooManyViewers as e:
        raise HTTPException(status.HTTP_429_TOO_MANY_REQUESTS, str(e)) from None
    except ViewerFailed as e:
        field = "rollout" if "rollout" in str(e) else "run_id"
        raise HTTPException(
            status.HTTP_422_UNPROCESSABLE_CONTENT, field_error(["body", field], str(e))
        ) from None
    return ViewerPublic(**viewer.public())


@router.get("")
def list_viewers(viewers: ViewersDep) -> ViewersPublic:
    """The viewers running now."""
    data = [ViewerPublic(**v.public()) for v in viewers.list()]
    return ViewersPublic(data=data, count=len(data))


@router.delete("/{viewer_id}", status_code=status.HTTP_204_NO_CONTENT)
def stop_viewer(viewer_id: IdPath, viewers: ViewersDep) -> Response:
    """Stop a viewer (SIGTERM, then SIGKILL after 5 s)."""
    if not viewers.stop(viewer_id):
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"viewer {viewer_id} not found")
    return Response(status_code=status.HTTP_204_NO_CONTENT)
