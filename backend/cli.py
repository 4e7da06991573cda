"""The `anycost` command: `anycost serve` starts the server, `anycost train …` runs the trainer.

`train` replaces this process with `python -m trainer …` (os.execv): the backend and its CLI
never import torch, and signals (Ctrl-C → checkpoint) go straight to the trainer.
"""

from __future__ import annotations

import argparse
import os
import socket
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from pydantic import ValidationError

from backend import jobs_cli


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="anycost", description="anycost: value-constrained RL lab")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    serve = sub.add_parser("serve", help="start the API server and dashboard")
    serve.add_argument("--host", help="interface to bind (default 127.0.0.1, or ANYCOST_HOST)")
    serve.add_argument("--port", type=int, help="TCP port (default 8000, or ANYCOST_PORT)")
    serve.add_argument("--data-dir", type=Path, help="data directory (default ./data)")
    serve.add_argument(
        "--database-url", help="SQLAlchemy URL (default sqlite:///<data-dir>/anycost.db)"
    )

    sub.add_parser(
        "train",
        help="train an agent: the arguments go to `python -m trainer` (anycost train --help)",
        add_help=False,
    )
    sub.add_parser(
        "view",
        help="open a run in the viser viewer: the arguments go to `python -m trainer.viewer`",
        add_help=False,
    )
    jobs_cli.add_commands(sub)  # submit, sweep, worker: backend/jobs_cli.py
    return parser


def serve(args: argparse.Namespace) -> int:
    import uvicorn

    from backend.main import create_app
    from backend.settings import Settings
    from storage import migrate

    overrides = {
        k: v
        for k, v in {
            "host": args.host,
            "port": args.port,
            "data_dir": args.data_dir,
            "database_url": args.database_url,
        }.items()
        if v is not None
    }
    try:
        settings = Settings(**overrides)
    except ValidationError as e:
        err = e.errors()[0]
        field = ".".join(map(str, err["loc"]))
        return _fail(f"invalid setting {field}: {err['msg']}")
    try:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        migrate.upgrade(settings.database_url)
    except Exception as e:  # noqa: BLE001 - any failure here is a bad URL or path: one line
        return _fail(f"cannot open the database {settings.database_url}: {_first_line(e)}")

    if (problem := _port_problem(settings.host, settings.port)) is not None:
        return _fail(f"cannot listen on {settings.host}:{settings.port}: {problem}")

    print(f"anycost dashboard: {settings.dashboard_url}", flush=True)
    app = create_app(settings)
    server = uvicorn.Server(
        uvicorn.Config(
            app,
            host=settings.host,
            port=settings.port,
            log_level="info",
            # a last resort: streams are ended by the hub below, other requests get this long
            timeout_graceful_shutdown=10,
        )
    )
    # On Ctrl-C / SIGTERM, end the open live streams so that the shutdown is not held up by them.
    app.state.hub.end_streams_when(lambda: server.should_exit)
    server.run()
    return 0


def _port_problem(host: str, port: int) -> str | None:
    """Why the server could not bind (address in use, unknown host), before uvicorn tries."""
    try:
        with socket.create_server((host, port)):
            return None
    except OSError as e:
        return e.strerror or str(e)


def train(argv: Sequence[str], module: str = "trainer") -> NoReturn:
    python = sys.executable
    os.execv(python, [python, "-m", module, *argv])


def _first_line(e: BaseException) -> str:
    text = str(e).strip() or type(e).__name__
    return text.splitlines()[0]


def _fail(message: str) -> int:
    print(f"anycost: error: {message}", file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # Everything after `train` belongs to the trainer's own parser, --help included.
    if argv[:1] == ["train"]:
        train(argv[1:])
    if argv[:1] == ["view"]:
        train(argv[1:], module="trainer.viewer")
    if argv[:1] and argv[0] in jobs_cli.COMMANDS:
        return jobs_cli.main(argv)
    args = build_parser().parse_args(argv)
    if args.command == "serve":
        return serve(args)
    return 2  # unreachable: argparse requires a known command


if __name__ == "__main__":
    sys.exit(main())
