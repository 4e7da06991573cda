"""Long result runs that survive sittings: each run has a fixed id in a local store, checkpoints,
and is resumed from its last checkpoint when the script is started again.

Used by the table scripts in this folder; the data (database, checkpoints) lives outside the work
tree by default, so a fresh checkout of the repository can pick the runs up again on this machine.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from storage import Store  # noqa: E402
from storage.migrate import upgrade  # noqa: E402
from trainer.cli import parse_config  # noqa: E402  (torch-free: config and argparse only)


@dataclass
class RunSpec:
    key: str  # e.g. "constrained/seed0"
    args: list[str]  # trainer CLI arguments, without --run-id/--resume/--data-dir
    steps: int
    meta: dict = field(default_factory=dict)


class RunBook:
    """Maps each RunSpec to a run id in `<data_dir>/anycost.db` and starts/resumes the trainer."""

    def __init__(self, data_dir: Path, experiment: str):
        self.data_dir = data_dir.expanduser().resolve()
        self.url = f"sqlite:///{self.data_dir / 'anycost.db'}"
        upgrade(self.url)
        self.store = Store(self.url, self.data_dir)
        self.experiment = experiment
        self.state_path = self.data_dir / f"{experiment}_runs.json"
        self.state = json.loads(self.state_path.read_text()) if self.state_path.exists() else {}

    def run_id(self, spec: RunSpec) -> int:
        if spec.key not in self.state:
            cfg, _ = parse_config(spec.args)  # the run row carries the config the trainer will use
            run = self.store.create_run(
                experiment=self.experiment,
                name=f"{self.experiment}-{spec.key.replace('/', '-')}",
                config=cfg.model_dump(mode="json"),
                task=cfg.task,
                method=cfg.method,
                seed=cfg.seed,
            )
            self.state[spec.key] = run.id
            self.state_path.write_text(json.dumps(self.state, indent=1))
        return self.state[spec.key]

    def steps_done(self, spec: RunSpec) -> int:
        ckpts = self.store.list_artifacts(self.run_id(spec), kind="checkpoint")
        return max((a.step or 0 for a in ckpts), default=0)

    def finished(self, spec: RunSpec) -> bool:
        return self.store.get_run(self.run_id(spec)).status == "succeeded"

    def command(self, spec: RunSpec) -> list[str]:
        rid = self.run_id(spec)
        cmd = [sys.executable, "-m", "trainer", *spec.args, "--run-id", str(rid)]
        cmd += ["--data-dir", str(self.data_dir), "--tracking-uri", self.url]
        if self.steps_done(spec) > 0:
            cmd.append("--resume")
        return cmd

    def run_all(self, specs: list[RunSpec], parallel: int) -> None:
        """Run every unfinished spec, `parallel` at a time; Ctrl-C/SIGTERM checkpoints them all."""
        todo = [s for s in specs if not self.finished(s)]
        running: dict[str, subprocess.Popen] = {}
        stopping = False

        def stop(*_):
            nonlocal stopping
            stopping = True
            for p in running.values():
                p.send_signal(signal.SIGTERM)  # the trainer checkpoints and exits

        signal.signal(signal.SIGTERM, stop)
        signal.signal(signal.SIGINT, stop)
        logs = self.data_dir / "logs"
        logs.mkdir(parents=True, exist_ok=True)
        while (todo or running) and not (stopping and not running):
            while todo and len(running) < parallel and not stopping:
                spec = todo.pop(0)
                log = open(logs / f"{spec.key.replace('/', '-')}.log", "a")  # noqa: SIM115
                cmd = self.command(spec)
                print(
                    f"start {spec.key} (run {self.run_id(spec)}): {' '.join(cmd[1:])}", flush=True
                )
                env = {**os.environ, "PYTHONUNBUFFERED": "1"}
                running[spec.key] = subprocess.Popen(
                    cmd, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT, env=env
                )
            time.sleep(2)
            for key, p in list(running.items()):
                if p.poll() is not None:
                    print(f"end {key}: exit {p.returncode}", flush=True)
                    del running[key]
