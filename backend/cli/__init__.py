"""The `anycost` command, one parser for all of its subcommands:

    serve            the API server and dashboard (serve.py)
    train, view      hand over to `python -m trainer` / `python -m trainer.viewer` (os.execv)
    submit, sweep    queue jobs on a running server over HTTP (remote.py)
    import           runs from TensorBoard event files or MLflow (imports.py)
    import-demo      the committed demo run into a store (demo.py)
    worker           run queued jobs from the database without serving the API (worker.py)

`train` and `view` replace this process: the backend and its CLI never import torch, and signals
(Ctrl-C → checkpoint) go straight to the trainer. Every error is one line on stderr (the parser
of storage/cli.py): exit code 2 for a bad command line or request, 1 when a server cannot be
reached or a waited-for job did not succeed.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from storage.cli import Parser, fail

HANDED_OVER = {"train": "trainer", "view": "trainer.viewer"}
"""subcommands whose arguments all belong to another program's parser, --help included"""


class CliError(Exception):
    """A command's failure, reported as `anycost <command>: error: <message>` with `code`."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


def build_parser() -> argparse.ArgumentParser:
    from backend.cli import demo, imports, remote, serve, worker

    parser = Parser(prog="anycost", description="anycost: value-constrained RL lab")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    serve.add_command(sub)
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
    remote.add_commands(sub)
    worker.add_command(sub)
    imports.add_command(sub)
    demo.add_command(sub)
    return parser


def hand_over(module: str, argv: Sequence[str]) -> NoReturn:
    python = sys.executable
    os.execv(python, [python, "-m", module, *argv])


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] and argv[0] in HANDED_OVER:
        hand_over(HANDED_OVER[argv[0]], argv[1:])
    parser = build_parser()
    # submit and sweep take the trainer's options besides their own: those are left over here
    args, rest = parser.parse_known_args(argv)
    if rest and not args.takes_config_options:
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    try:
        return args.run(args, rest) if args.takes_config_options else args.run(args)
    except CliError as e:
        fail(str(e), f"anycost {args.command}", e.code)
