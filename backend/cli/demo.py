"""`anycost import-demo`: the committed demo run (results/demo/, a trained conditional constrained
cheetah: results/demo_export.py says how it was made) as a finished run of the store, with its
metrics, evaluations, rollouts, λ heatmaps and checkpoint, so "run live" opens a policy that
follows the target slider. `--if-empty` imports only into a store without runs: `make run` calls
it, so a fresh clone's dashboard opens on a real run. Importing twice skips the second time."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from backend.cli import CliError
from backend.cli.settings import settings_from
from backend.settings import REPO_ROOT

DEMO_BUNDLE = REPO_ROOT / "results" / "demo" / "cheetah-conditional"
DEMO_TAG = "demo"


def add_command(sub: Any) -> None:
    p = sub.add_parser("import-demo", help="add the committed demo run (a trained cheetah policy)")
    p.add_argument(
        "--to",
        help="where the run goes: http://host:port of a server, sqlite:///file.db "
        "or postgresql://… (default: $ANYCOST_TRACKING_URI, else the store `anycost "
        "serve` opens: .env / ANYCOST_DATABASE_URL, else ./data/anycost.db)",
    )
    p.add_argument("--if-empty", action="store_true", help="only into a store that has no runs")
    p.add_argument("--bundle", type=Path, default=DEMO_BUNDLE, help=argparse.SUPPRESS)
    p.add_argument(
        "--data-dir", type=Path, default=Path("./data"), help=argparse.SUPPRESS
    )  # with --to
    p.set_defaults(run=import_demo_command, takes_config_options=False)


def import_demo_command(args: argparse.Namespace) -> int:
    from storage.errors import StorageError
    from storage.importers.bundle import import_bundle
    from storage.run_bundle import BundleError
    from storage.sinks import SinkUnavailable
    from storage.tracker import TRACKING_URI_ENV, Tracker, redact_uri, resolve_tracking_uri

    data_dir = args.data_dir
    if args.to is None and not os.environ.get(TRACKING_URI_ENV):
        # the store `anycost serve` opens (.env, ANYCOST_DATABASE_URL / ANYCOST_DATA_DIR, ./data)
        settings = settings_from()
        to, data_dir = settings.database_url, settings.data_dir
    else:
        to = resolve_tracking_uri(args.to, args.data_dir)
    try:
        tracker = Tracker.from_uri(to, data_dir=data_dir)
    except ValueError as e:
        raise CliError(f"--to: {e}") from None
    try:
        if args.if_empty and tracker.find_runs("id > 0", limit=1):
            print("the store has runs: no demo imported (without --if-empty it is)", flush=True)
            return 0
        report = import_bundle(args.bundle, tracker, tags=(DEMO_TAG,))
    except BundleError as e:
        raise CliError(str(e)) from None
    except SinkUnavailable as e:
        raise CliError(f"{redact_uri(to)}: {e}", code=1) from None
    except StorageError as e:
        raise CliError(str(e)) from None
    finally:
        tracker.close()
    for line in report.lines():
        print(line, flush=True)
    return 0
