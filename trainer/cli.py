"""``python -m trainer`` / ``anycost train``: command-line options generated from TrainConfig.

Every TrainConfig field is an option (``--eval-every``, ``--target-range LO HI`` …) whose help is
the field's docstring; run options (tracking URI, data dir, run id, resume) come on top. A bad
option or value prints one line naming it and exits with code 2.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import types
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from storage.cli import Parser, fail
from trainer.config import TrainConfig, error_message, field_docs


def _option(name: str) -> str:
    return "--" + name.replace("_", "-")


def _field_kwargs(annotation: Any) -> dict[str, Any]:
    """argparse keyword arguments for one TrainConfig field's type."""
    args = typing.get_args(annotation)
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        annotation = next(a for a in args if a is not type(None))
        args = typing.get_args(annotation)
    if annotation is bool:
        return {"action": argparse.BooleanOptionalAction}
    if typing.get_origin(annotation) is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return {"type": args[0], "nargs": "+", "metavar": "N"}
        return {"type": args[0], "nargs": len(args), "metavar": ("LO", "HI")[: len(args)]}
    return {"type": annotation}


_BOUND_SIGNS = {"gt": ">", "ge": "≥", "lt": "<", "le": "≤"}


def _range(field: Any) -> str:
    """`; range > 0, ≤ 10000000000` from the field's bounds (the schema's minimum/maximum)."""
    parts = [
        f"{sign} {getattr(m, attr)}"
        for m in field.metadata
        for attr, sign in _BOUND_SIGNS.items()
        if getattr(m, attr, None) is not None
    ]
    return f"; range {', '.join(parts)}" if parts else ""


def build_parser() -> argparse.ArgumentParser:
    # named=False: `error: …` lines, which the backend reads from a job's log
    p = Parser(
        prog="python -m trainer", description="Train a value-constrained MPO agent.", named=False
    )
    docs = field_docs()
    for name, field in TrainConfig.model_fields.items():
        default = field.default
        help_ = f"{docs.get(name, '')} (default: {default}, or the task preset{_range(field)})"
        p.add_argument(_option(name), dest=name, default=None, help=help_, **_field_kwargs(
            field.annotation
        ))  # fmt: skip
    run = p.add_argument_group("run")
    run.add_argument("--tracking-uri", help="http://host:port, sqlite:///path or postgresql://… "
                     "(default: $ANYCOST_TRACKING_URI, else <data dir>/anycost.db)")  # fmt: skip
    run.add_argument("--data-dir", default="./data", help="data directory (default ./data)")
    run.add_argument(
        "--run-id", type=int, help="attach to an existing run (job-created or resumed)"
    )
    run.add_argument("--resume", action="store_true", help="continue --run-id from its checkpoint")
    run.add_argument("--name", help="run name")
    run.add_argument("--experiment", default="default", help="experiment name")
    return p


def parse_config(argv: Sequence[str] | None = None) -> tuple[TrainConfig, argparse.Namespace]:
    """Parse the command line into a validated TrainConfig (exit 2 with one line otherwise)."""
    args = build_parser().parse_args(argv)
    given = {
        k: tuple(v) if isinstance(v, list) else v
        for k, v in vars(args).items()
        if k in TrainConfig.model_fields and v is not None
    }
    try:
        cfg = TrainConfig(**given)
    except ValidationError as e:
        fail("; ".join(_describe(err) for err in e.errors()))
    if args.resume and args.run_id is None:
        fail("--resume: needs --run-id N (the run to continue)")
    return cfg, args


def _describe(err: Any) -> str:
    msg = error_message(err)
    if err["loc"]:
        return f"{_option(str(err['loc'][0]))}: {msg}"
    field, _, rest = msg.partition(": ")  # model-level checks start with the field's name
    if field in TrainConfig.model_fields:
        return f"{_option(field)}: {rest}"
    return msg


def main(argv: Sequence[str] | None = None) -> int:
    cfg, args = parse_config(argv)
    from trainer.checkpoint import CheckpointError
    from trainer.learner import wants_compile
    from trainer.loop import Trainer, resolve_device  # torch loads only for a valid config

    try:
        resolve_device(cfg.device)
        wants_compile(cfg)
    except ValueError as e:
        fail(f"--{e}")
    from storage.provenance import collect as collect_provenance
    from storage.tracker import Tracker, resolve_tracking_uri

    data_dir = Path(args.data_dir)
    data_dir.mkdir(parents=True, exist_ok=True)
    uri = resolve_tracking_uri(args.tracking_uri, data_dir)
    tracker = Tracker.from_uri(uri, data_dir=str(data_dir))
    config = cfg.model_dump(mode="json")
    tracker.start_run(
        name=args.name, experiment=args.experiment, config=config, task=cfg.task,
        method=cfg.method, seed=cfg.seed, run_id=args.run_id,
    )  # fmt: skip
    print(f"run {tracker.run_id}: {cfg.task} {cfg.method} seed {cfg.seed}", flush=True)
    try:
        # the first attempt's provenance stays: a resumed attempt is the same run's code
        provenance = {} if args.resume else {"provenance": collect_provenance()}
        tracker.log_params({**config, **provenance})
        trainer = Trainer(cfg, tracker)
        if args.resume and not trainer.resume():
            print(f"run {tracker.run_id} has no checkpoint; starting from step 0", flush=True)
        trainer.run()
    except KeyboardInterrupt:  # Ctrl-C twice: the person chose to quit without the checkpoint
        print("interrupted: quit without writing a checkpoint", file=sys.stderr, flush=True)
        tracker.call_timeout_s = tracker.close_timeout_s = 5.0  # no long waits on the way out
        with contextlib.suppress(Exception):
            tracker.log_event("interrupted", {"message": "quit by a second Ctrl-C"})
            tracker.set_status("cancelled")
        tracker.close()
        return 130
    except BaseException as e:
        tracker.log_event("error", {"type": type(e).__name__, "message": str(e)})
        tracker.set_status("failed")
        tracker.close()
        if isinstance(e, CheckpointError):  # a refused checkpoint is the user's to fix: one line
            fail(str(e))
        raise
    tracker.close()
    return 0
