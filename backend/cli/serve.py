"""`anycost serve`: migrate the database, then run the API server and dashboard (uvicorn)."""

from __future__ import annotations

import argparse
import socket
from pathlib import Path
from typing import Any

from backend.cli import CliError
from backend.cli.settings import settings_from


def add_command(sub: Any) -> None:
    serve = sub.add_parser("serve", help="start the API server and dashboard")
    serve.add_argument("--host", help="interface to bind (default 127.0.0.1, or ANYCOST_HOST)")
    serve.add_argument("--port", type=int, help="TCP port (default 8000, or ANYCOST_PORT)")
    serve.add_argument("--data-dir", type=Path, help="data directory (default ./data)")
    serve.add_argument(
        "--database-url", help="SQLAlchemy URL (default sqlite:///<data-dir>/anycost.db)"
    )
    serve.set_defaults(run=serve_command, takes_config_options=False)


def serve_command(args: argparse.Namespace) -> int:
    import uvicorn

    from backend.main import create_app

    settings = settings_from(
        host=args.host, port=args.port, data_dir=args.data_dir, database_url=args.database_url
    )
    if (problem := _port_problem(settings.host, settings.port)) is not None:
        raise CliError(f"cannot listen on {settings.host}:{settings.port}: {problem}")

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
