"""What every executor shares: the trainer's command line for a job, and reading its log.

A job's config is the validated TrainConfig dump; it goes to `python -m trainer` as options
(`--target-range 0 1`, `--record-rollouts`/`--no-record-rollouts`), never as a shell string, so
no config value can inject a command. The tracking URI goes by environment (`target_env`): the
command line of every process is world-readable in /proc/PID/cmdline.
"""

from __future__ import annotations

import os
import re
import signal
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from storage.tracker import TRACKING_URI_ENV


@dataclass(frozen=True)
class TrainerTarget:
    """Where a trainer process reports: the tracking URI and the artifact data directory."""

    tracking_uri: str
    data_dir: str


def config_args(config: Mapping[str, Any]) -> list[str]:
    """TrainConfig fields as trainer CLI options (None values and empty lists, such as no
    eval_extra_targets, are left to the trainer's default: an option with no value is an error)."""
    out: list[str] = []
    for key, value in config.items():
        if value is None or (isinstance(value, list | tuple) and not value):
            continue
        opt = "--" + key.replace("_", "-")
        if isinstance(value, bool):
            out.append(opt if value else "--no-" + key.replace("_", "-"))
        elif isinstance(value, list | tuple):
            out += [opt, *(_text(v) for v in value)]
        else:
            out += [opt, _text(value)]
    return out


def _text(v: Any) -> str:
    # repr keeps a float exact (1e-05, not a rounded 0.00001); ints and strings print as is
    return repr(v) if isinstance(v, float) else str(v)


def trainer_args(
    config: Mapping[str, Any], run_id: int, target: TrainerTarget, resume: bool
) -> list[str]:
    """Everything after `python -m trainer` for one attempt of a job. The tracking URI is not
    among them (it may hold the database password): `target_env` carries it."""
    args = [*config_args(config), "--run-id", str(run_id), "--data-dir", target.data_dir]
    return args + (["--resume"] if resume else [])


def target_env(target: TrainerTarget) -> dict[str, str]:
    """The environment variables that tell a trainer (or viewer) where to report."""
    return {TRACKING_URI_ENV: target.tracking_uri}


def log_relpath(job_id: int, attempt: int) -> str:
    """The attempt's log file, relative to the run's artifact directory."""
    return f"logs/job-{job_id}-attempt-{attempt}.log"


def tail_lines(path: Path, n: int, max_bytes: int = 1 << 20) -> list[str]:
    """The last `n` lines of a text file, reading at most `max_bytes` from its end."""
    if n <= 0 or not path.is_file():
        return []
    with open(path, "rb") as f:
        f.seek(0, os.SEEK_END)
        size = f.tell()
        f.seek(max(0, size - max_bytes))
        data = f.read()
    lines = data.decode("utf-8", "replace").splitlines()
    if size > max_bytes:
        lines = lines[1:]  # the first line read is probably cut
    return lines[-n:]


# A Python exception line ("ValueError: …", "torch.OutOfMemoryError: …"), the trainer CLI's own
# "error: …" line, or a line the kernel/shell writes for a killed process.
_ERROR_LINE = re.compile(
    r"^(?:[A-Za-z_][\w.]*(?:Error|Exception|Interrupt|Exit)\b.*|error: .*|.*\bKilled\b.*)$"
)


def last_error_line(path: Path | None) -> str | None:
    """The most recent line of the log that reads as an error, if any."""
    if path is None:
        return None
    for line in reversed(tail_lines(path, 200)):
        text = line.strip()
        if text and _ERROR_LINE.match(text):
            return text[:500]
    return None


def describe_exit(exit_code: int | None) -> str:
    """`exit code 1`, or `killed by SIGKILL` for a negative (signal) return code."""
    if exit_code is None:
        return "exit status unknown"
    if exit_code < 0:
        try:
            return f"killed by {signal.Signals(-exit_code).name}"
        except ValueError:
            return f"killed by signal {-exit_code}"
    return f"exit code {exit_code}"
