"""The comparison peer for bench/ingest.py: MLflow's tracking server with a SQLite backend.

MLflow lives in its own venv (bench/.peers/mlflow-venv, made here with `python -m venv` and `pip
install mlflow`, kept between runs) so that its pins never touch anycost's lock file. Its server
runs on a free loopback port; the logging client (bench/mlflow_client.py) runs in that venv too.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from harness import wait_healthy

HERE = Path(__file__).resolve().parent
VENV = HERE / ".peers" / "mlflow-venv"
PY = VENV / "bin" / "python"
# A migrated, empty MLflow database, copied for each run: MLflow's own start-up migrations of a
# fresh file take longer than the measurement itself and are not what we compare.
TEMPLATE_DB = HERE / ".peers" / "mlflow-empty.db"


# MLflow's client and server without telemetry (no network here, and none in a benchmark)
QUIET = {"MLFLOW_ENABLE_TELEMETRY": "false", "MLFLOW_DISABLE_TELEMETRY": "true"}


def fill(script: str, db: Path, *args: str, log) -> tuple[str, float]:
    """Run ``script`` (Python that logs runs with MLflow's client into ``sqlite:///db`` and prints
    "<experiment id> <seconds>" last) in MLflow's venv; that experiment id and seconds."""
    out = subprocess.run(
        [str(PY), "-c", script, f"sqlite:///{db}", *args],
        capture_output=True, text=True, check=True, env={**os.environ, **QUIET},
    )  # fmt: skip
    exp_id, seconds = out.stdout.split()[-2:]
    log(f"  filled in {float(seconds):.0f} s (experiment {exp_id})")
    return exp_id, float(seconds)


def ensure_installed(log) -> float:  # a print-like callable
    """Create the venv and pip-install mlflow unless already there; seconds spent (0 if cached)."""
    if PY.exists() and _has_mlflow():
        return 0.0
    t0 = time.monotonic()
    log(f"installing mlflow into {VENV} (first run only) ...")
    shutil.rmtree(VENV, ignore_errors=True)
    subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    subprocess.run(
        [str(PY), "-m", "pip", "install", "-q", "--disable-pip-version-check", "mlflow"],
        check=True,
    )
    spent = time.monotonic() - t0
    log(f"mlflow installed in {spent:.0f} s")
    return spent


def _has_mlflow() -> bool:
    r = subprocess.run([str(PY), "-c", "import mlflow"], capture_output=True)
    return r.returncode == 0


def version() -> str:
    out = subprocess.run(
        [str(PY), "-c", "import mlflow; print(mlflow.__version__)"], capture_output=True, text=True
    )
    return out.stdout.strip()


@dataclass
class MlflowServer:
    url: str
    process: subprocess.Popen
    startup_s: float

    def stop(self) -> None:
        # `mlflow server` forks uvicorn workers; they share its process group (started below)
        try:
            os.killpg(self.process.pid, 15)
            self.process.wait(timeout=15)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(self.process.pid, 9)


def start(workdir: Path, port: int, log) -> MlflowServer:
    """`mlflow server` over a SQLite file in `workdir`, answering /health."""
    workdir.mkdir(parents=True, exist_ok=True)
    db = workdir / "mlflow.db"
    if TEMPLATE_DB.exists():
        shutil.copyfile(TEMPLATE_DB, db)
    t0 = time.monotonic()
    proc = _spawn(db, workdir, port)
    url = f"http://127.0.0.1:{port}"
    wait_healthy(f"{url}/health", proc, workdir / "mlflow-server.log", timeout=180)
    startup = time.monotonic() - t0
    if not TEMPLATE_DB.exists():  # keep the freshly migrated, still empty database for next time
        shutil.copyfile(db, TEMPLATE_DB)
    log(f"mlflow server up in {startup:.1f} s at {url}")
    return MlflowServer(url, proc, startup)


def start_on(db: Path, workdir: Path, port: int, log) -> MlflowServer:
    """`mlflow server` over an existing SQLite store `db` (filled beforehand)."""
    t0 = time.monotonic()
    proc = _spawn(db, workdir, port)
    url = f"http://127.0.0.1:{port}"
    wait_healthy(f"{url}/health", proc, workdir / "mlflow-server.log", timeout=180)
    log(f"mlflow server up in {time.monotonic() - t0:.1f} s at {url}")
    return MlflowServer(url, proc, time.monotonic() - t0)


def _spawn(db: Path, workdir: Path, port: int) -> subprocess.Popen:
    cmd = [
        str(VENV / "bin" / "mlflow"),
        "server",
        "--backend-store-uri",
        f"sqlite:///{db}",
        "--default-artifact-root",
        (workdir / "artifacts").as_uri(),
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--workers",
        "1",
    ]
    env = {
        **os.environ,
        **QUIET,
        # MLflow 3 starts a job runner and 8 huey consumers beside the server (GenAI jobs); on
        # 2 cores they would compete with the server for half a minute after /health answers
        "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false",
    }
    with open(workdir / "mlflow-server.log", "w") as out:
        return subprocess.Popen(
            cmd, stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True
        )


def ingest(
    url: str, batches: tuple[int, ...], max_points: int, max_seconds: float, keys: int
) -> dict:
    """Run bench/mlflow_client.py in MLflow's venv (one process for every batch size, so the
    import of mlflow is paid once); {batch size: {points, seconds, stored_k0, expected_k0}}."""
    sizes = ",".join(map(str, batches))
    out = subprocess.run(
        [
            str(PY),
            str(HERE / "mlflow_client.py"),
            url,
            sizes,
            str(max_points),
            str(max_seconds),
            str(keys),
        ],
        capture_output=True,
        text=True,
        timeout=len(batches) * (max_seconds + 120),
        env={**os.environ, **QUIET},
    )
    if out.returncode != 0:
        raise RuntimeError(f"mlflow client failed: {out.stderr[-2000:]}")
    return {int(k): v for k, v in json.loads(out.stdout.strip().splitlines()[-1]).items()}
