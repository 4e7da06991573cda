"""Rerun: the bundled web viewer, a run's recordings (.rrd) and sweep-level Pareto recordings.

GET /api/rerun/viewer/                    the viewer page (append ?url=<recording URL>)
GET /api/rerun/viewer/{file}              its script, wasm and icons
GET /api/rerun/runs/{run_id}/recordings   rollouts, training recording, heatmaps, live URL
GET /api/rerun/runs/{run_id}/rrd/{path}   one .rrd artifact, with the headers viewers need
GET /api/rerun/experiments/{id}/pareto.rrd   (penalty, reward) per run and evaluation,
GET /api/rerun/sweeps/{id}/pareto.rrd        of an experiment's or a sweep's runs
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from urllib.parse import quote

from fastapi import APIRouter, HTTPException, Request, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, RedirectResponse, Response
from starlette.background import BackgroundTask

from backend.api.bounds import IdPath
from backend.api.deps import SettingsDep, StoreDep
from backend.api.errors import field_error
from backend.api.schemas.rerun import HeatmapPublic, RecordingPublic, RunRecordings
from backend.services.rerun_assets import ViewerUnavailable, viewer_for
from storage import Store
from storage.protocol import RUN_FILE, url

router = APIRouter(prefix="/rerun", tags=["rerun"])

# Any origin may read recordings (a viewer on another port, e.g. `rerun --web-viewer`), and a
# training recording grows while its run goes, so it is never cached.
RRD_HEADERS = {
    "Access-Control-Allow-Origin": "*",
    "Access-Control-Expose-Headers": "Content-Length, Content-Range, Accept-Ranges",
    "Cache-Control": "no-cache",
}


def viewer_url(request: Request, recording: str) -> str:
    """The bundled viewer's URL opening `recording` (an absolute URL, http or rerun+http)."""
    return f"{_viewer_base(request)}?hide_welcome_screen&url={quote(recording, safe='')}"


def _viewer_base(request: Request) -> str:
    return str(request.url_for("rerun_viewer_index"))


def _absolute(request: Request, path: str) -> str:
    return str(request.base_url).rstrip("/") + path


@router.get("/viewer", include_in_schema=False)
def rerun_viewer_redirect(request: Request) -> RedirectResponse:
    """The viewer loads its files relative to its page: the page needs its trailing slash."""
    query = f"?{request.url.query}" if request.url.query else ""
    return RedirectResponse(_viewer_base(request) + query, status.HTTP_307_TEMPORARY_REDIRECT)


@router.get("/viewer/", response_class=FileResponse, name="rerun_viewer_index")
def rerun_viewer_index(settings: SettingsDep) -> FileResponse:
    """The Rerun web viewer of the installed rerun-sdk (same version as the recordings)."""
    return _asset(settings.data_dir, "index.html")


@router.get("/viewer/{name}", response_class=FileResponse)
def rerun_viewer_asset(name: str, settings: SettingsDep) -> FileResponse:
    """One file of the viewer (script, wasm, icons)."""
    return _asset(settings.data_dir, name)


def _asset(data_dir: Path, name: str) -> FileResponse:
    viewer = viewer_for(data_dir / "rerun-web")
    try:
        path, media = viewer.asset(name)
    except KeyError:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"the viewer has no file {name!r}") from None
    except ViewerUnavailable as e:
        raise HTTPException(status.HTTP_503_SERVICE_UNAVAILABLE, str(e)) from None
    # Versioned directory: the files of one rerun version never change (the page may).
    cache = "no-cache" if name == "index.html" else "public, max-age=86400"
    return FileResponse(path, media_type=media, headers={"Cache-Control": cache})


def _rrd_path(run_id: int, path: str) -> str:
    return f"/api/rerun/runs/{run_id}/rrd/{quote(path)}"


@router.get("/runs/{run_id}/recordings")
def run_recordings(run_id: IdPath, request: Request, store: StoreDep) -> RunRecordings:
    """A run's Rerun recordings (rollouts by evaluation step, then the training recording),
    λ heatmap images, and the live stream's URL while the run is running."""
    run = store.get_run(run_id)
    recordings = []
    for kind in ("rerun-rollout", "rerun-training"):
        for a in store.list_artifacts(run_id, kind=kind):
            rrd = _absolute(request, _rrd_path(run_id, a.path))
            recordings.append(
                RecordingPublic(
                    path=a.path,
                    kind=a.kind,
                    step=a.step,
                    url=rrd,
                    viewer_url=viewer_url(request, rrd),
                    metadata=dict(a.metadata or {}),
                )  # fmt: skip
            )
    heatmaps = [
        HeatmapPublic(
            path=a.path,
            step=a.step,
            metadata=dict(a.metadata or {}),
            url=url(RUN_FILE, run_id=run_id, path=a.path),
        )  # fmt: skip
        for a in store.list_artifacts(run_id, kind="lambda-heatmap")
    ]
    live = None
    if run.status == "running":
        events = store.list_events(run_id, kind="rerun-live")
        live = events[-1].payload.get("url") if events else None
    return RunRecordings(
        run_id=run_id, viewer=_viewer_base(request), recordings=recordings, heatmaps=heatmaps,
        live_url=live, live_viewer_url=viewer_url(request, live) if live else None,
        pareto_viewer_url=viewer_url(
            request, _absolute(request, f"/api/rerun/experiments/{run.experiment_id}/pareto.rrd")
        ),
    )  # fmt: skip


@router.get("/runs/{run_id}/rrd/{path:path}", response_class=FileResponse)
def run_rrd(run_id: IdPath, path: str, store: StoreDep) -> FileResponse:
    """One of the run's .rrd files (400 if the path leaves the run's directory)."""
    if not path.endswith(".rrd"):
        raise RequestValidationError(field_error(["path", "path"], "path: must name an .rrd file"))
    full = store.artifact_file(run_id, path)
    return FileResponse(full, media_type="application/octet-stream", headers=RRD_HEADERS)


@router.options("/runs/{run_id}/rrd/{path:path}", include_in_schema=False)
def run_rrd_preflight(run_id: IdPath, path: str) -> Response:
    """CORS preflight of a ranged fetch from a viewer on another origin."""
    headers = {**RRD_HEADERS, "Access-Control-Allow-Methods": "GET, HEAD, OPTIONS",
               "Access-Control-Allow-Headers": "Range"}  # fmt: skip
    return Response(status_code=status.HTTP_204_NO_CONTENT, headers=headers)


def _pareto_file(store: Store, runs: list, rid: str) -> FileResponse:
    from backend.services.pareto import pareto_points, write_pareto  # rerun: imported on use

    points = pareto_points(store, [r.id for r in runs])
    if not points:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "no evaluations yet in these runs")
    tmp = Path(tempfile.mkdtemp(prefix="anycost-pareto-"))
    path = tmp / f"{rid}.rrd"
    write_pareto(path, points, rid)

    def cleanup() -> None:
        path.unlink(missing_ok=True)
        tmp.rmdir()

    return FileResponse(
        path,
        media_type="application/octet-stream",
        headers=RRD_HEADERS,
        background=BackgroundTask(cleanup),
    )


# Path parameters, not a query: the viewer mangles the query string of the URL it opens.
@router.get("/experiments/{experiment_id}/pareto.rrd", response_class=FileResponse)
def experiment_pareto(experiment_id: IdPath, store: StoreDep) -> FileResponse:
    """Reward/penalty Pareto recording over an experiment's runs."""
    store.get_experiment(experiment_id)
    runs, _ = store.list_runs(experiment_id=experiment_id)
    return _pareto_file(store, runs, f"experiment{experiment_id}-pareto")


@router.get("/sweeps/{sweep_id}/pareto.rrd", response_class=FileResponse)
def sweep_pareto(sweep_id: IdPath, store: StoreDep) -> FileResponse:
    """Reward/penalty Pareto recording over a sweep's runs (tagged sweep:<id>)."""
    runs, _ = store.list_runs(tag=f"sweep:{sweep_id}")
    if not runs:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"sweep {sweep_id} has no runs")
    return _pareto_file(store, runs, f"sweep{sweep_id}-pareto")
