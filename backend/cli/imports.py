"""`anycost import tensorboard DIR` and `anycost import mlflow --tracking-uri URI`: a lab's old
runs beside its new ones (storage/importers/). Runs go where a script's runs go: `--to`, else
$ANYCOST_TRACKING_URI, else the store `make run` serves (./data). Importing again skips the runs
imported before, so a directory that gained runs can be imported again."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from backend.cli import CliError
from storage.cli import Parser

TO_HELP = (
    "where the runs go: http://host:port of a server, sqlite:///file.db or postgresql://… "
    "(default: $ANYCOST_TRACKING_URI, else ./data/anycost.db, the store `make run` serves)"
)


def add_command(sub: Any) -> None:
    imp = sub.add_parser("import", help="import runs from TensorBoard event files or MLflow")
    kinds = imp.add_subparsers(dest="source", required=True, parser_class=Parser)
    tb = kinds.add_parser("tensorboard", help="every directory of event files under DIR, a run")
    tb.add_argument("dir", type=Path, help="a TensorBoard log directory")
    tb.add_argument("--experiment", help="anycost experiment (default: DIR's name)")
    tb.add_argument("--to", help=TO_HELP)
    tb.add_argument("--data-dir", type=Path, default=Path("./data"), help=argparse.SUPPRESS)
    tb.set_defaults(run=import_command, takes_config_options=False)
    ml = kinds.add_parser("mlflow", help="MLflow's experiments and runs (needs mlflow-skinny)")
    ml.add_argument("--tracking-uri", required=True,
                    help="MLflow's: http://host:5000, sqlite:///mlflow.db, a mlruns directory")  # fmt: skip
    ml.add_argument("--experiment", action="append", dest="experiments", metavar="NAME",
                    help="only this MLflow experiment (repeatable; default: all)")  # fmt: skip
    ml.add_argument("--to", help=TO_HELP)
    ml.add_argument("--data-dir", type=Path, default=Path("./data"), help=argparse.SUPPRESS)
    ml.set_defaults(run=import_command, takes_config_options=False)


def import_command(args: argparse.Namespace) -> int:
    from storage.errors import StorageError
    from storage.importers.mlflow import MlflowMissing, import_mlflow
    from storage.importers.tensorboard import import_dir
    from storage.importers.tfevents import EventFileError
    from storage.sinks import SinkUnavailable
    from storage.tracker import Tracker, redact_uri, resolve_tracking_uri

    to = resolve_tracking_uri(args.to, args.data_dir)
    try:
        tracker = Tracker.from_uri(to, data_dir=args.data_dir)
    except ValueError as e:
        raise CliError(f"--to: {e}") from None
    try:
        if args.source == "tensorboard":
            report = import_dir(args.dir, tracker, args.experiment)
        else:
            report = import_mlflow(args.tracking_uri, tracker, args.experiments)
    except (FileNotFoundError, EventFileError, LookupError, MlflowMissing) as e:
        raise CliError(str(e)) from None
    except OSError as e:  # a directory or file that cannot be read
        raise CliError(f"{e.filename or args.source}: {e.strerror or e}") from None
    except SinkUnavailable as e:
        raise CliError(f"{redact_uri(to)}: {e}", code=1) from None
    except StorageError as e:
        raise CliError(str(e)) from None
    except Exception as e:  # MLflow's own errors (an unreachable server, a bad URI): one line
        if type(e).__module__.startswith("mlflow"):
            raise CliError(f"MLflow at {args.tracking_uri}: {e}", code=1) from None
        raise
    finally:
        tracker.close()
    for line in report.lines():
        print(line, flush=True)
    return 0
