"""Seed a running anycost server with runs and metrics through its HTTP API (for dashboard tests).

Deterministic curves: each run's eval reward and penalty approach a final value that depends on
its method and seed, so tests can compute what every view must show from what was stored.
Run by hand to fill a dev server: `uv run python tests/frontend/dashboard_seed.py http://127.0.0.1:8000`.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import httpx
from support.patience import patient
from support.server import CLIENT_HEADERS

STEPS = 20_000
EVAL_EVERY = 2_000


@dataclass
class SeededRun:
    id: int
    task: str
    method: str
    seed: int
    config: dict[str, Any]
    final: dict[str, float] = field(default_factory=dict)
    """the latest value stored for each eval key"""


def _final_values(task: str, method: str, seed: int, alpha: float | None) -> dict[str, float]:
    """What a run ends at: the constrained one with the lowest penalty, as in the paper."""
    base_r = {
        "constrained": 0.89,
        "unconstrained": 0.88,
        "original": 0.9,
        "fixed-penalty": 0.8,
    }.get(method, 0.85)
    base_p = {"constrained": 0.3, "unconstrained": 1.9, "original": 0.7, "fixed-penalty": 0.5}.get(
        method, 1.0
    )
    if alpha is not None:
        base_p += 1000 * alpha
    r = base_r + 0.01 * seed
    p = base_p + 0.05 * seed
    out = {
        "eval/sampled/reward_full": r,
        "eval/sampled/penalty_full": p,
        "eval/sampled/reward_last_half": min(r + 0.1, 1.0),
        "eval/sampled/penalty_last_half": p / 2,
    }
    if task == "cheetah-velocity":  # Tables II/III's cells leave the first 100 ms out
        out["eval/sampled/overshoot"] = (0.02 if method == "constrained" else 0.1) + 0.01 * seed
        out["eval/sampled/velocity"] = out["eval/sampled/overshoot"] + 0.1
        out["eval/sampled/penalty_settled"] = p * 0.9
    out["eval/reward"] = out["eval/sampled/reward_full"]
    out["eval/penalty"] = out["eval/sampled/penalty_full"]
    return out


def _series(final: dict[str, float], t0: float) -> dict[str, dict[str, list]]:
    """Eval curves rising to `final`, and train/critic/lagrange keys with a NaN gap."""
    steps = list(range(EVAL_EVERY, STEPS + 1, EVAL_EVERY))
    frac = [1 - math.exp(-3 * s / STEPS) for s in steps]
    scale = frac[-1]
    body: dict[str, dict[str, list]] = {}
    for key, v in final.items():
        body[key] = {
            "step": steps,
            "value": [v * f / scale for f in frac],
            "wall_time": [t0 + s / 100 for s in steps],
        }
    dense = list(range(500, STEPS + 1, 500))
    body["train/policy_loss"] = {
        "step": dense,
        "value": [("nan" if i == 10 else 1 / (1 + i)) for i in range(len(dense))],
        "wall_time": [t0 + s / 100 for s in dense],
    }
    body["lagrange/lambda_mean"] = {
        "step": dense,
        "value": [math.exp(-i / 10) for i in range(len(dense))],
        "wall_time": [t0 + s / 100 for s in dense],
    }
    return body


def create_run(
    client: httpx.Client,
    task: str,
    method: str,
    seed: int,
    *,
    alpha: float | None = None,
    bound: float | None = None,
    target: float | None = None,
    target_range: tuple[float, float] | None = None,
    status: str = "succeeded",
    metrics: bool = True,
) -> SeededRun:
    config: dict[str, Any] = {"task": task, "method": method, "seed": seed, "steps": STEPS}
    for k, v in (("alpha", alpha), ("bound", bound), ("target", target)):
        if v is not None:
            config[k] = v
    if target_range is not None:
        config["target_range"] = list(target_range)
    res = client.post(
        "/api/runs",
        json={
            "name": f"{task}-{method}-s{seed}",
            "task": task,
            "method": method,
            "seed": seed,
            "config": config,
            "status": "running",
        },
    )
    res.raise_for_status()
    run = SeededRun(res.json()["id"], task, method, seed, config)
    if metrics:
        run.final = _final_values(task, method, seed, alpha)
        body = _series(run.final, time.time() - STEPS / 100)
        if target_range is not None:
            for z, (ov, pen) in {"0": (0.01, 80.0), "0.5": (0.04 + 0.01 * seed, 300.0)}.items():
                for key, v in (
                    (f"eval/sampled/z={z}/overshoot", ov),
                    (f"eval/sampled/z={z}/penalty_full", pen + 20.0),
                    (f"eval/sampled/z={z}/penalty_settled", pen),
                ):
                    body[key] = {"step": [STEPS], "value": [v], "wall_time": [time.time()]}
                    run.final[key] = v
        client.post(f"/api/runs/{run.id}/metrics", json=body).raise_for_status()
    # what every run records as it starts (storage/provenance.py)
    provenance = {"git_commit": f"{run.id:040x}", "git_dirty": "false", "host": "lab-1",
                  "command": f"python -m trainer --task {task} --seed {seed}"}  # fmt: skip
    client.post(f"/api/runs/{run.id}/params", json={"params": {"provenance": provenance}})
    if status != "running":
        client.patch(f"/api/runs/{run.id}", json={"status": status}).raise_for_status()
    return run


def seed_all(base_url: str) -> list[SeededRun]:
    """The standard data set: Table I runs with seeds, velocity runs, and one live run."""
    runs: list[SeededRun] = []
    with httpx.Client(base_url=base_url, headers=CLIENT_HEADERS, timeout=patient(10)) as c:
        for seed in range(3):
            runs.append(create_run(c, "cartpole-swingup", "constrained", seed, bound=0.9))
        for seed in range(2):
            runs.append(create_run(c, "cartpole-swingup", "unconstrained", seed))
            runs.append(create_run(c, "cartpole-swingup", "original", seed))
        runs.append(create_run(c, "cartpole-swingup", "fixed-penalty", 0, alpha=0.001))
        for seed in range(2):
            runs.append(
                create_run(c, "cheetah-velocity", "clipped-penalty", seed, alpha=0.001, target=0.1)
            )
            runs.append(
                create_run(c, "cheetah-velocity", "constrained", seed, bound=0.1, target=0.1)
            )
        # Table II's unbounded row: the fixed penalty on the raw velocity
        runs.append(create_run(c, "cheetah-velocity", "fixed-penalty", 0, alpha=0.001, target=0.1))
        runs.append(create_run(c, "cheetah-velocity", "constrained", 0, target_range=(0.0, 0.5)))
        runs.append(create_run(c, "humanoid-stand", "constrained", 0, bound=0.9, status="running"))
    return runs


if __name__ == "__main__":
    for r in seed_all(sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8000"):
        print(r.id, r.task, r.method, r.seed)
