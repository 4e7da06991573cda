"""Where a run came from and what it ran on, recorded as it starts (what MLflow and W&B record
by default): the git commit and whether the tree had uncommitted changes, the command line, the
host, and the versions of Python and the numeric packages. Logged as params under
`provenance.` (the run page lists them); nothing here imports torch or MuJoCo to read a version.

The command line is stored with its secrets masked (`redact_command`): a URL's password and the
value of any option whose name says token, password, secret or key. anycost's own processes keep
secrets off their command lines anyway; a user's script may not.
"""

from __future__ import annotations

import contextlib
import platform
import re
import shlex
import socket
import subprocess
import sys
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path

from storage.tracker import redact_uri

PACKAGES = ("torch", "mujoco", "dm-control", "numpy")


def collect(cwd: str | Path | None = None) -> dict[str, str]:
    """The provenance of a process started in `cwd` (default: the current directory)."""
    out = {
        "command": shlex.join(redact_command(getattr(sys, "orig_argv", sys.argv))),
        "host": socket.gethostname(),
        "python": platform.python_version(),
    }
    for name in PACKAGES:
        with contextlib.suppress(metadata.PackageNotFoundError):  # not installed: not listed
            out[name.replace("-", "_")] = metadata.version(name)
    out.update(_git(Path(cwd or Path.cwd())))
    return out


_SECRET_OPTION = re.compile(r"^--?[\w-]*(token|passw(or)?d|secret|key)[\w-]*$", re.IGNORECASE)
MASK = "***"


def redact_command(argv: Sequence[str]) -> list[str]:
    """`argv` with URL passwords and the values of secret-named options replaced by ***."""
    out: list[str] = []
    hide_next = False
    for arg in argv:
        if hide_next:
            out.append(MASK)
            hide_next = False
            continue
        name, eq, _ = arg.partition("=")
        if _SECRET_OPTION.match(name):
            out.append(f"{name}={MASK}" if eq else arg)
            hide_next = not eq
            continue
        out.append(redact_uri(arg) if "://" in arg else arg)
    return out


def _git(cwd: Path) -> dict[str, str]:
    """The commit checked out in `cwd` and whether tracked files differ from it; nothing where
    `cwd` is no git checkout or git is missing."""

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(
                ["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10
            )
        except (OSError, subprocess.TimeoutExpired):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if not commit:
        return {}
    changes = git("status", "--porcelain", "--untracked-files=no")
    out = {"git_commit": commit}
    if changes is not None:
        out["git_dirty"] = "true" if changes else "false"
    return out
