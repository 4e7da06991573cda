"""`anycost worker`: run queued jobs from the database without serving the API.

The process that docker-compose starts beside a backend whose own executor is off; any number
of workers (and backends) can share one database, since claiming a job is atomic
(storage/jobs.py).
"""

from __future__ import annotations

import argparse
import logging
import signal
import threading
from pathlib import Path
from typing import Any

from backend.cli.settings import settings_from

HELP = "run queued jobs from the database (beside a server whose executor is off)"


def add_command(sub: Any) -> None:
    worker = sub.add_parser("worker", help=HELP, allow_abbrev=False)
    worker.add_argument("--executor", choices=("local", "ray"), help="default: ANYCOST_EXECUTOR")
    worker.add_argument("--max-jobs", type=int, help="jobs at once (default: ANYCOST_MAX_JOBS)")
    worker.add_argument("--data-dir", type=Path, help="data directory (default ./data)")
    worker.add_argument("--database-url", help="database (default sqlite:///<data-dir>/anycost.db)")
    worker.set_defaults(run=worker_command, takes_config_options=False)


def worker_command(args: argparse.Namespace) -> int:
    from backend.jobs.scheduler import build_scheduler
    from storage import Store

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    settings = settings_from(
        data_dir=args.data_dir, database_url=args.database_url, max_jobs=args.max_jobs
    )
    kind = args.executor or (settings.executor if settings.executor != "off" else "local")
    store = Store(settings.database_url, settings.data_dir)
    scheduler = build_scheduler(settings, store, executor=kind)
    assert scheduler is not None
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    scheduler.start()
    print(f"anycost worker {scheduler.worker_id}: {kind} executor, up to {settings.max_jobs} jobs", flush=True)  # fmt: skip
    stop.wait()
    print("anycost worker: stopping (running jobs checkpoint and go back to the queue)", flush=True)
    scheduler.stop()
    store.close()
    return 0
