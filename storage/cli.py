"""The command-line parser of every anycost command (`anycost …`, `python -m trainer`,
`python -m trainer.viewer`): a usage error is one line on stderr and exit code 2, never
argparse's usage dump, and `fail()` ends a command the same way for errors found later.

It lives in storage because storage is the one package that both the backend and the trainer
import, and it is free of torch and FastAPI, so neither side pulls in the other's dependencies.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any, NoReturn


def fail(message: str, prog: str | None = None, code: int = 2) -> NoReturn:
    """Print `prog: error: message` (or `error: message` without a prog) on stderr and exit."""
    prefix = f"{prog}: error: " if prog else "error: "
    print(prefix + message, file=sys.stderr, flush=True)
    raise SystemExit(code)


class Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line: `prog: error: … (see prog --help)`.

    With `named=False` the line is `error: …` alone: the trainer and the viewer write it, and the
    backend, which launches them, reports their last `error:` line as the reason a job or a viewer
    failed (backend/jobs/command.py, backend/services/viewers.py).
    """

    def __init__(self, *args: Any, named: bool = True, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.named = named

    def error(self, message: str) -> NoReturn:
        if self.named:
            fail(f"{message} (see {self.prog} --help)", self.prog)
        fail(message)
