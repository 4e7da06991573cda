"""A job survives its server being SIGKILLed twice: each time the trainer (told by the kernel's
parent-death signal, which arrives more than once) writes its checkpoint, the next server resumes
it from there, and in the end the job succeeds with every metric point stored exactly once.

Also: a job whose trainer had already finished when its server died is not run again."""

from __future__ import annotations

import signal
import socket
from pathlib import Path

import pytest
from support.jobs import tiny, wait_for, wait_state, wait_step
from support.server import ServerProcess

from backend.jobs.command import TrainerTarget
from backend.jobs.local import LocalExecutor, pid_alive
from backend.jobs.recovery import Recovery, WorkerId
from storage import Store, migrate
from storage.jobs import JobQueue

pytestmark = [
    pytest.mark.slow,
    pytest.mark.timeout(240),
]  # slow: `anycost serve` and its trainer processes

ENV = {
    "ANYCOST_MAX_JOBS": "1",
    "ANYCOST_SCHEDULER_POLL_INTERVAL": "0.2",
    "ANYCOST_HEARTBEAT_INTERVAL": "1",
    "ANYCOST_CANCEL_GRACE": "20",
}
# small networks (tests/trainer/test_smoke.py FAST), few updates, a checkpoint every 50 steps.
# ~600 steps/s. A kill lands up to ~1 s of steps after the step the test waited for (the
# trainer's metric flush, the poll, a loaded server's reply): 600 steps once let the second
# attempt finish before its server died (no SIGTERM line, with the fuzz loading both cores);
# 2000 leave each kill seconds of margin, so the trainer is still mid-job when its server dies.
STEPS = 2000
JOB = tiny(
    steps=STEPS, learning_starts=50, log_every=25, checkpoint_every=50, eval_every=STEPS,
    updates_per_step=0.25, policy_hidden=[32, 32], critic_hidden=[32, 32], seq_len=3,
    eval_max_steps=30,
)  # fmt: skip


def _kill_server_mid_job(server, job_id: int, at_step: int) -> int:
    """SIGKILL `server` once the job logged `at_step`; returns the step its trainer stopped at."""
    running = wait_step(server.client, job_id, at_step, timeout=120)
    server.process.send_signal(signal.SIGKILL)
    server.process.wait(10)
    server.stop()
    wait_for(lambda: not pid_alive(running["pid"]), 40, "the orphaned trainer to exit")
    # this attempt's own log: the directory holds every attempt's, in no particular order
    logs = server.data_dir / "runs" / str(running["run_id"]) / "logs"
    text = (logs / f"job-{job_id}-attempt-{running['attempts']}.log").read_text()
    marker = "stopping (SIGTERM): writing a checkpoint at step "
    assert marker in text, f"the trainer did not stop mid-job:\n{text}"
    return int(text.rsplit(marker, 1)[1].split()[0])


def test_job_resumes_from_its_checkpoint_after_two_server_sigkills(tmp_path: Path) -> None:
    data = tmp_path / "data"
    server = ServerProcess.start(data, env=ENV)
    job_id = server.client.post("/api/jobs", json={"config": JOB}).json()["id"]
    first_stop = _kill_server_mid_job(server, job_id, 25)

    server = ServerProcess.start(data, env=ENV)
    second_stop = _kill_server_mid_job(server, job_id, first_stop + 25)
    assert second_stop > first_stop

    server = ServerProcess.start(data, env=ENV)
    try:
        c = server.client
        done = wait_state(c, job_id, ("succeeded", "failed", "cancelled"), timeout=150)
        assert done["state"] == "succeeded" and done["attempts"] == 3, done
        run = c.get(f"/api/runs/{done['run_id']}").json()
        assert run["status"] == "succeeded"
        logs = data / "runs" / str(done["run_id"]) / "logs"
        text = {n: (logs / f"job-{job_id}-attempt-{n}.log").read_text() for n in (1, 2, 3)}
        for n, stop in ((2, first_stop), (3, second_stop)):  # continued from the checkpoint
            assert f"resumed from checkpoints/step_{stop}.pt at step {stop}" in text[n]
        text = text[3]
        assert f"succeeded at step {STEPS}" in text
        series = c.get(
            f"/api/runs/{done['run_id']}/metrics", params={"max_points": 1_000_000}
        ).json()["series"]
        twice = {k: len(s["step"]) - len(set(s["step"])) for k, s in series.items()}
        assert not any(twice.values()), twice  # no (key, step) stored twice
        logged = sorted(
            {*range(25, STEPS + 1, 25), first_stop, second_stop}
        )  # + the stops' own lines
        assert series["env/steps_per_s"]["step"] == logged  # and none lost
        assert series["eval/sampled/reward_full"]["step"] == [STEPS]
        summary = run["summary"]
        assert all(summary[k]["count"] == len(s["step"]) for k, s in series.items())
    finally:
        server.stop()


def test_a_job_that_succeeded_while_its_server_was_down_is_not_run_again(
    tmp_path: Path,
) -> None:
    url = f"sqlite:///{tmp_path / 'anycost.db'}"
    migrate.upgrade(url)
    store = Store(url, tmp_path)
    queue = JobQueue(store)
    job = queue.submit(tiny())
    dead = f"{socket.gethostname()}:{2**22 + 1}:0abc"  # no such pid: its scheduler is gone
    queue.claim(dead, "local", 1)
    store.set_status(job.run_id, "succeeded")  # the trainer's last word before the server died
    me = WorkerId.new()
    target = TrainerTarget(store.url, str(tmp_path))
    recovery = Recovery(
        queue, LocalExecutor(target, tmp_path), me, on_lost="requeue", lost_after_s=60,
        grace_s=1, log_file=lambda j: tmp_path / "log",
    )  # fmt: skip
    try:
        recovery.sweep()
        after = queue.get(job.id)
        assert (after.state, after.attempts) == ("succeeded", 1), after
        assert store.get_run(job.run_id).status == "succeeded"
        assert queue.claim(str(me), "local", 1) == []  # nothing queued to run again
    finally:
        store.close()
