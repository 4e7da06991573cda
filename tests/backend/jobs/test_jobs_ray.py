"""The Ray executor against a real local Ray head (ANYCOST_EXECUTOR=ray).

Ray binds some ports on every interface and may pick a non-loopback node address, so the head,
the backend and the trainers run inside a loopback-only network namespace (`unshare -n`, root):
`test_ray_executor` runs the tests of ray_inside_netns.py there; they start the head on
127.0.0.1 with this test's own auth token, run jobs through it and stop it. It is skipped only where
Ray cannot start (not installed, no namespace, `ray start` failing), saying why.
"""

from __future__ import annotations

import os
import secrets
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from support.jobs import RAY_NETNS_ENV as INNER
from support.paths import REPO
from support.patience import patient
from support.timeline import ENV as TIMELINE

pytestmark = pytest.mark.slow  # a Ray head, a backend and trainers


@pytest.mark.timeout(480)
def test_ray_executor(tmp_path: Path) -> None:
    pytest.importorskip("ray.job_submission", reason="Ray is not installed (pip install 'anycost[ray]')")  # fmt: skip
    if os.environ.get(INNER):
        pytest.skip("already inside the namespace")
    if not shutil.which("unshare") or not shutil.which("ip"):
        pytest.skip("needs unshare and ip (util-linux, iproute2) for a loopback-only namespace")
    probe = subprocess.run(["unshare", "-n", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot create a network namespace (needs root): {probe.stderr.strip()}")
    env = {
        **{k: v for k, v in os.environ.items() if k != TIMELINE},  # the inner run is this test's
        INNER: "1",
        "RAY_AUTH_TOKEN": secrets.token_hex(32),  # this test's own token (token auth stays on)
        "RAY_USAGE_STATS_ENABLED": "0",
    }
    inner = Path(__file__).with_name("ray_inside_netns.py")  # not test_*.py: collected only here
    script = f"ip link set lo up && exec {sys.executable} -m pytest -x -q -rs -p no:cacheprovider {inner}"  # fmt: skip
    try:
        done = subprocess.run(
            ["unshare", "-n", "bash", "-c", script], cwd=REPO, env=env, capture_output=True,
            text=True, timeout=patient(450),
        )  # fmt: skip
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"the Ray test did not finish in time:\n{e.stdout}")
    out = done.stdout + done.stderr
    if done.returncode == 0 and "1 skipped" in out:
        reason = next((ln for ln in out.splitlines() if ln.startswith("SKIPPED")), out[-500:])
        pytest.skip(f"Ray could not start here: {reason}")
    assert done.returncode == 0 and "1 passed" in out, out[-6000:]


@pytest.mark.parametrize(
    ("config", "resources"),
    [({"actors": 1}, (1.0, 0.0)), ({"actors": 3}, (4.0, 0.0)), ({"device": "cuda"}, (1.0, 1.0))],
)
def test_entrypoint_resources(config: dict, resources: tuple[float, float]) -> None:
    from backend.jobs.ray import entrypoint_resources

    assert entrypoint_resources(config) == resources
