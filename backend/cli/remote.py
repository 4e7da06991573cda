"""`anycost submit` and `anycost sweep`: queue jobs on a running server over HTTP.

The server is --server, or ANYCOST_SERVER (default http://127.0.0.1:8000); ANYCOST_API_TOKEN is
sent when set. The config options are the trainer's own (`anycost submit --task cartpole-swingup
--method constrained --steps 300`), parsed by the trainer's parser and validated again by the
server, whose 422 comes back as one line per field.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

from backend.cli import CliError

DEFAULT_SERVER = "http://127.0.0.1:8000"
ENDED = ("succeeded", "failed", "cancelled")
HELP = {
    "submit": "queue a training job on a running server (options: those of `anycost train`)",
    "sweep": "queue a sweep: a grid or a preset (table-1, table-2, table-3) on a running server",
}


def add_commands(sub: Any) -> None:
    """Register `submit` and `sweep` on `anycost`'s subparsers."""
    for name, run in (("submit", submit), ("sweep", sweep)):
        # no abbreviations: `--seed 0` is the trainer's option, not a prefix of `--seeds`
        p = sub.add_parser(
            name, help=HELP[name], allow_abbrev=False,
            epilog="Any `anycost train` option sets the job's config.",
        )  # fmt: skip
        p.add_argument("--server", default=os.environ.get("ANYCOST_SERVER", DEFAULT_SERVER))
        p.add_argument("--experiment", help="experiment of the run(s)")
        p.add_argument("--priority", type=int, default=0, help="higher runs first")
        p.add_argument("--json", action="store_true", help="print the server's JSON answer")
        p.set_defaults(run=run, takes_config_options=True)
    submit_parser = sub.choices["submit"]
    submit_parser.add_argument("--job-name", help="the run's name")
    submit_parser.add_argument("--wait", action="store_true", help="follow the job until it ends")
    sweep_parser = sub.choices["sweep"]
    sweep_parser.add_argument("--preset", help="table-1, table-2 or table-3 (--list-presets)")
    sweep_parser.add_argument("--seeds", type=int, default=4, help="seeds per preset combination")
    sweep_parser.add_argument(
        "--grid", action="append", default=[], metavar="FIELD=V1,V2",
        help="values of one field (repeatable), e.g. --grid alpha=3e-3,1e-3",
    )  # fmt: skip
    sweep_parser.add_argument("--sweep-name", help="the sweep's name")
    sweep_parser.add_argument(
        "--list-presets", action="store_true", help="show the presets and exit"
    )


# ---- config options and grid values ---------------------------------------------------------
def config_from_options(options: Sequence[str]) -> dict[str, Any]:
    """Trainer options (`--task x --steps 300`) → the config fields they set."""
    from trainer.cli import build_parser as trainer_parser
    from trainer.config import TrainConfig

    ns = trainer_parser().parse_args(list(options))  # exits 2 with one line on a bad option
    return {
        k: list(v) if isinstance(v, tuple | list) else v
        for k, v in vars(ns).items()
        if k in TrainConfig.model_fields and v is not None
    }


def parse_grid(items: Sequence[str]) -> dict[str, list[Any]]:
    """`FIELD=V1,V2` items → {field: [v1, v2]}; values read as JSON where they are JSON."""
    grid: dict[str, list[Any]] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key or not text:
            raise CliError(f"--grid {item!r}: expected FIELD=V1,V2,…")
        grid[key.strip().replace("-", "_")] = [_value(v) for v in _split(text)]
    return grid


def _split(text: str) -> list[str]:
    """Split on commas outside brackets, so `target_range=[0,0.5],[0,1]` is two values."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        depth += ch == "["
        depth -= ch == "]"
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    return [p.strip() for p in [*parts, cur] if p.strip()]


def _value(text: str) -> Any:
    try:
        return json.loads(text)
    except ValueError:
        return text


# ---- HTTP ---------------------------------------------------------------------------------------
def _request(method: str, server: str, path: str, body: Any = None) -> Any:
    import httpx

    from storage.protocol import CLIENT_HEADER

    headers = {CLIENT_HEADER: "cli"}  # backend/api/security.py: bodyless writes need it
    if token := os.environ.get("ANYCOST_API_TOKEN"):
        headers["Authorization"] = f"Bearer {token}"
    try:
        r = httpx.request(method, server.rstrip("/") + path, json=body, headers=headers, timeout=60)
    except httpx.HTTPError as e:
        raise CliError(f"cannot reach the server at {server} ({e}); is `anycost serve` running?", 1) from None  # fmt: skip
    if r.status_code >= 400:
        raise CliError(_error_text(r))
    return r.json()


def _error_text(r: Any) -> str:
    try:
        detail = r.json().get("detail")
    except ValueError:
        return f"HTTP {r.status_code}: {r.text[:200]}"
    if isinstance(detail, list):  # 422: one "field: message" per problem
        return "; ".join(
            ".".join(str(p) for p in d.get("loc", []) if p != "body") + f": {d.get('msg')}"
            for d in detail
        )
    return f"HTTP {r.status_code}: {detail}"


# ---- commands -----------------------------------------------------------------------------------
def submit(args: argparse.Namespace, options: Sequence[str]) -> int:
    body = {"config": config_from_options(options), "priority": args.priority}
    if args.experiment:
        body["experiment"] = args.experiment
    if args.job_name:
        body["name"] = args.job_name
    job = _request("POST", args.server, "/api/jobs", body)
    cfg = job["config"]
    print(json.dumps(job) if args.json else f"job {job['id']} {job['state']} (run {job['run_id']}): {cfg['task']} {cfg['method']} seed {cfg['seed']}", flush=True)  # fmt: skip
    return _wait(args.server, job["id"]) if args.wait else 0


def _wait(server: str, job_id: int) -> int:
    last = None
    while True:
        job = _request("GET", server, f"/api/jobs/{job_id}")
        p = job["progress"]
        line = f"job {job_id} {job['state']}: step {p['steps_done']}/{p['steps_total']}"
        if line != last:
            print(line, flush=True)
            last = line
        if job["state"] in ENDED:
            if job["error"]:
                print(f"job {job_id}: {job['error']}", file=sys.stderr)
            return 0 if job["state"] == "succeeded" else 1
        time.sleep(2)


def sweep(args: argparse.Namespace, options: Sequence[str]) -> int:
    if args.list_presets:
        for p in _request("GET", args.server, "/api/sweeps/presets"):
            print(f"{p['name']}: {p['description']}\n  base {json.dumps(p['base'])}\n  grid {json.dumps(p['grid'])}")  # fmt: skip
        return 0
    grid = parse_grid(args.grid)
    if not grid and not args.preset:
        raise CliError("give --preset NAME or at least one --grid FIELD=V1,V2")
    body: dict[str, Any] = {"base": config_from_options(options), "grid": grid}
    body.update(priority=args.priority, seeds=args.seeds)
    for key, value in (("preset", args.preset), ("name", args.sweep_name), ("experiment", args.experiment)):  # fmt: skip
        if value:
            body[key] = value
    sw = _request("POST", args.server, "/api/sweeps", body)
    if args.json:
        print(json.dumps(sw))
    else:
        print(f"sweep {sw['id']}: {len(sw['jobs'])} jobs queued ({sw['dropped']} combinations dropped as inapplicable or repeated)")  # fmt: skip
    return 0
