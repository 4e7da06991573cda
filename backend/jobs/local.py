"""The local executor: each attempt is `python -m trainer …` in its own process group.

stdout and stderr go to the attempt's log file in the run's artifact directory. Cancel sends
SIGTERM to the whole group (the trainer checkpoints, marks its run cancelled and exits 0); the
scheduler sends SIGKILL when the grace period runs out.

On Linux each trainer also asks the kernel for SIGTERM when the scheduler thread that started it
dies (PR_SET_PDEATHSIG), so a backend killed with SIGKILL leaves no orphan trainer writing to a
run nobody watches: the trainers checkpoint and exit, and the next start requeues and resumes
them (backend/jobs/recovery.py). The kernel sends the signal each time the orphan is handed to a
new parent: when the server dies, first to another of its still-running threads, then to init,
so a trainer gets SIGTERM twice ~10 ms apart; trainer/stopping.py ignores the repeat. The request is made by a two-line launcher that then execs the
trainer, rather than by a `preexec_fn`, which is unsafe in a threaded server.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

from backend.jobs.command import TrainerTarget, target_env, trainer_args
from backend.jobs.executor import Handle, Outcome
from storage.entities import Job

PR_SET_PDEATHSIG = 1
# argv: <expected parent pid> <program> <args…>. Exits at once if the parent is already gone
# (it died between fork and prctl), so the death signal can never be missed.
_LAUNCHER = (
    "import ctypes,os,signal,sys\n"
    f"ctypes.CDLL(None, use_errno=True).prctl({PR_SET_PDEATHSIG}, signal.SIGTERM)\n"
    "os.getppid() == int(sys.argv[1]) or sys.exit(143)\n"
    "os.execv(sys.argv[2], sys.argv[2:])"
)


class LocalExecutor:
    name = "local"
    keeps_running = False

    def __init__(self, target: TrainerTarget, cwd: Path, python: str = sys.executable):
        self.target = target
        self.cwd = cwd
        self.python = python

    def command(self, job: Job, resume: bool) -> list[str]:
        assert job.run_id is not None
        trainer = [self.python, "-m", "trainer", *trainer_args(job.config, job.run_id, self.target, resume)]  # fmt: skip
        if sys.platform.startswith("linux"):
            return [self.python, "-c", _LAUNCHER, str(os.getpid()), *trainer]
        return trainer

    def start(self, job: Job, log_file: Path, resume: bool) -> Handle:
        assert job.run_id is not None
        log_file.parent.mkdir(parents=True, exist_ok=True)
        env = {**os.environ, **target_env(self.target), "PYTHONUNBUFFERED": "1"}
        env.setdefault("OMP_NUM_THREADS", "1")  # one core per trainer unless told otherwise
        cmd = self.command(job, resume)
        with open(log_file, "ab") as out:
            stamp = datetime.now(UTC).isoformat(timespec="seconds")
            what = "resuming from the last checkpoint" if resume else "starting"
            out.write(f"[anycost] {stamp} job {job.id} attempt {job.attempts}: {what}\n".encode())
            out.flush()
            proc = subprocess.Popen(
                cmd, cwd=self.cwd, env=env, stdin=subprocess.DEVNULL, stdout=out,
                stderr=subprocess.STDOUT, start_new_session=True,
            )  # fmt: skip
        return Handle(job.id, job.run_id, job.attempts, log_file, pid=proc.pid, process=proc)

    def poll(self, handle: Handle) -> Outcome | None:
        assert handle.process is not None
        code = handle.process.poll()
        return None if code is None else Outcome(code)

    def cancel(self, handle: Handle) -> None:
        signal_group(handle.pid, signal.SIGTERM)

    def kill(self, handle: Handle) -> None:
        signal_group(handle.pid, signal.SIGKILL)

    def attach(self, job: Job, log_file: Path) -> Handle | None:
        return None  # a process started by another scheduler cannot be waited for


def signal_group(pid: int | None, sig: int) -> None:
    """Signal the process group led by `pid` (the trainer and any actor processes it forked)."""
    if pid is None:
        return
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pid, sig)


def pid_alive(pid: int | None) -> bool:
    """True for a live process (a zombie counts as gone)."""
    if pid is None or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    stat = Path(f"/proc/{pid}/stat")
    with contextlib.suppress(OSError, IndexError):
        return stat.read_text().rsplit(")", 1)[1].split()[0] != "Z"
    return True


def is_trainer_of(pid: int | None, run_id: int | None) -> bool:
    """Whether `pid` is a trainer attached to `run_id` (guards against a reused pid)."""
    if not pid_alive(pid) or run_id is None:
        return False
    try:
        args = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return False  # no /proc (not Linux): cannot tell, so never signal it
    return b"trainer" in args and any(
        a == b"--run-id" and b == str(run_id).encode() for a, b in zip(args, args[1:], strict=False)
    )


def stop_orphan(pid: int, grace_s: float) -> None:
    """SIGTERM a trainer's group (it checkpoints), SIGKILL it if it outlives the grace period."""
    signal_group(pid, signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    while pid_alive(pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    if pid_alive(pid):
        signal_group(pid, signal.SIGKILL)
        time.sleep(0.2)
