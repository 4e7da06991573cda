"""Long result runs as sweeps of the jobs API: the machinery users have, so that a table's runs
are in the dashboard (Jobs, Sweeps, Runs, Compare) while they train.

A script lists its runs as RunSpecs (trainer arguments, one key per run such as
"constrained/seed0"). The RunBook groups them by what precedes "/seed": each group is one sweep,
its base the group's trainer options and its grid the seeds. By default the book starts an
`anycost serve` of its own on ``data_dir`` (loopback, a free port, ``parallel`` jobs at once) and
prints its dashboard URL; with ``server`` it submits to a server that is already running (the
app from `make run`, say). A sweep that exists under the same name is picked up, not submitted
again, so starting a script a second time carries on: the server requeues the jobs it was running
when it stopped, and each resumes from its last checkpoint (backend/jobs/recovery.py). Ctrl-C
stops the book's own server, whose trainers checkpoint first; a server given with ``server`` is
left running with the jobs on it.

Reports read the runs back through the same API (``book.store``: get_run, read_series and
metric_summary, as storage.Store has them).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from storage.protocol import CLIENT_HEADER  # noqa: E402
from trainer.cli import parse_config  # noqa: E402  (torch-free: config and argparse only)
from trainer.config import TrainConfig  # noqa: E402

TERMINAL = ("succeeded", "failed", "cancelled")
POLL_S = 20.0


@dataclass
class RunSpec:
    key: str  # e.g. "constrained/seed0"
    args: list[str]  # trainer CLI arguments, with --seed and --experiment
    steps: int
    meta: dict = field(default_factory=dict)

    @property
    def group(self) -> str:
        """The sweep this run belongs to: the key without its "/seedN"."""
        return self.key.rsplit("/seed", 1)[0]


def spec_job(spec: RunSpec) -> tuple[dict[str, Any], int, str]:
    """(the job config without the seed, the seed, the experiment) of a spec: the fields its
    arguments give, as the trainer's own parser reads them (the server fills in the preset)."""
    cfg, args = parse_config(spec.args)
    given = {
        k: list(v) if isinstance(v, tuple) else v
        for k, v in vars(args).items()
        if k in TrainConfig.model_fields and v is not None and k != "seed"
    }
    return given, cfg.seed, args.experiment


def _job_seed(sweep: dict, job: dict) -> int:
    """The seed a sweep's job trains: its grid value, else the sweep's base config's."""
    return int(job["values"].get("seed", sweep["base_config"].get("seed", 0)))


class ApiStore:
    """What the reports read, over the HTTP API, in the shapes storage.Store returns."""

    def __init__(self, client: httpx.Client) -> None:
        self.client = client

    def _get(self, path: str, **params: Any) -> Any:
        r = self.client.get(path, params=params)
        r.raise_for_status()
        return r.json()

    def get_run(self, run_id: int) -> SimpleNamespace:
        run = self._get(f"/api/runs/{run_id}")
        for key in ("started_at", "ended_at"):
            run[key] = datetime.fromisoformat(run[key]) if run.get(key) else None
        return SimpleNamespace(**run)

    def read_series(self, run_id: int, keys: list[str], max_points: int | None = None) -> dict:
        body = self._get(
            f"/api/runs/{run_id}/metrics", keys=",".join(keys), max_points=max_points or 1_000_000
        )
        return {run_id: body["series"]}

    def metric_summary(self, run_id: int) -> dict:
        return self._get(f"/api/runs/{run_id}/metrics/summary")


class RunBook:
    """A result script's runs as sweeps on an anycost server (see the module's docstring)."""

    def __init__(
        self, data_dir: Path, experiment: str, server: str | None = None, parallel: int = 2
    ) -> None:
        self.data_dir = data_dir.expanduser().resolve()
        self.experiment = experiment
        self.parallel = parallel
        self.proc: subprocess.Popen | None = None
        self.url = server.rstrip("/") if server else None
        self.client: httpx.Client | None = None
        self.poll_s = POLL_S

    # --- the server --------------------------------------------------------------------------
    def open(self, run_jobs: bool = True) -> RunBook:
        """Connect: to ``server``, or start one on data_dir (``run_jobs=False``: it only serves
        the stored runs, for a report, and runs no job)."""
        headers = {CLIENT_HEADER: "results"}
        if self.url is None:
            self.url = self._start_server(run_jobs)
        elif token := os.environ.get("ANYCOST_API_TOKEN"):  # a server of the lab's, with a token
            headers["Authorization"] = f"Bearer {token}"
        self.client = httpx.Client(base_url=self.url, headers=headers, timeout=60)
        self.client.get("/api/health").raise_for_status()
        return self

    def _start_server(self, run_jobs: bool) -> str:
        self.data_dir.mkdir(parents=True, exist_ok=True)
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        env = {k: v for k, v in os.environ.items() if not k.startswith("ANYCOST_")}
        env.update(
            ANYCOST_MAX_JOBS=str(self.parallel), ANYCOST_EXECUTOR="local" if run_jobs else "off"
        )
        log = open(self.data_dir / "server.log", "a")  # noqa: SIM115  (the child's, for its life)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "backend.cli", "serve", "--host", "127.0.0.1", "--port",
             str(port), "--data-dir", str(self.data_dir)],
            cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
        )  # fmt: skip
        url = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise SystemExit(f"anycost serve exited (log: {self.data_dir / 'server.log'})")
            try:
                if httpx.get(f"{url}/api/health", timeout=2).status_code == 200:
                    return url
            except httpx.TransportError:
                pass
            time.sleep(0.5)
        self.close()
        raise SystemExit(
            f"anycost serve did not answer in 120 s (log: {self.data_dir / 'server.log'})"
        )

    def close(self) -> None:
        """Stop the book's own server: SIGTERM, so its trainers checkpoint and their jobs wait
        in the queue for the next start."""
        if self.client is not None:
            self.client.close()
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(120)
            except subprocess.TimeoutExpired:
                self.proc.kill()

    @property
    def store(self) -> ApiStore:
        assert self.client is not None, "RunBook.open() first"
        return ApiStore(self.client)

    # --- sweeps ------------------------------------------------------------------------------
    def sweep_name(self, group: str, specs: list[RunSpec]) -> str:
        return f"{self.experiment}/{group} ({max(s.steps for s in specs)} steps)"

    @staticmethod
    def _more_seeds_name(name: str, seeds: list[int]) -> str:
        """The name of a later sweep that adds `seeds` to the group's sweep `name`."""
        return f"{name[:-1]}; seeds {','.join(map(str, seeds))})"

    @staticmethod
    def _of_group(sweep_name: str, name: str) -> bool:
        """Whether `sweep_name` is the group's sweep `name` or one that added seeds to it."""
        return sweep_name == name or sweep_name.startswith(f"{name[:-1]}; seeds ")

    def _sweeps(self) -> dict[str, dict]:
        assert self.client is not None
        r = self.client.get("/api/sweeps", params={"limit": 1000})
        r.raise_for_status()
        return {s["name"]: s for s in r.json()["data"] if s["name"]}

    def _groups(self, specs: list[RunSpec]) -> dict[str, list[RunSpec]]:
        groups: dict[str, list[RunSpec]] = {}
        for s in specs:
            groups.setdefault(s.group, []).append(s)
        return groups

    def submit(self, specs: list[RunSpec]) -> None:
        """One sweep per group that the server does not have yet."""
        assert self.client is not None
        known = self._sweeps()
        for group, members in self._groups(specs).items():
            name = self.sweep_name(group, members)
            # Seeds the group's sweeps already hold are resumed, not submitted again; asking for
            # more seeds (or other ones) later adds a sweep of the missing seeds only.
            held = {
                _job_seed(sweep, job)
                for sweep_name, sweep in known.items()
                if self._of_group(sweep_name, name)
                for job in sweep["jobs"]
            }
            jobs = [spec_job(s) for s in members]
            base, _, experiment = jobs[0]
            if any(j[0] != base or j[2] != experiment for j in jobs):
                raise ValueError(f"{group}: its runs differ in more than the seed")
            missing = sorted(j[1] for j in jobs if j[1] not in held)
            if not missing:
                continue
            if held:
                name = self._more_seeds_name(name, missing)
            body = {"name": name, "experiment": experiment, "base": base,
                    "grid": {"seed": missing}}  # fmt: skip
            r = self.client.post("/api/sweeps", json=body)
            if r.status_code != 201:
                raise SystemExit(f"sweep {name}: {r.status_code} {r.text}")
            print(f"submitted sweep {r.json()['id']}: {name}", flush=True)

    def runs(self, specs: list[RunSpec] | None = None) -> dict[str, int]:
        """spec key → run id, for every job of this experiment's sweeps that has a run (or
        only those of ``specs``)."""
        out: dict[str, int] = {}
        wanted = None if specs is None else {s.key for s in specs}
        prefix = f"{self.experiment}/"
        for name, sweep in self._sweeps().items():
            if not name.startswith(prefix):
                continue
            group = name[len(prefix) :].rsplit(" (", 1)[0]
            for job in sweep["jobs"]:
                key = f"{group}/seed{_job_seed(sweep, job)}"
                # sweeps come newest first: a key run again at another length is its newest run
                if job["run_id"] is not None and (wanted is None or key in wanted):
                    out.setdefault(key, job["run_id"])
        return out

    def wait(self, specs: list[RunSpec]) -> None:
        """Print the sweeps' progress until every job has ended."""
        names = {self.sweep_name(g, m) for g, m in self._groups(specs).items()}
        last = ""
        while True:
            sweeps = [
                s for n, s in self._sweeps().items() if any(self._of_group(n, g) for g in names)
            ]
            line = "; ".join(
                f"sweep {s['id']} {s['name']}: "
                + ", ".join(f"{n} {state}" for state, n in sorted(s["states"].items()) if n)
                + f" ({s['progress']['steps_done']}/{s['progress']['steps_total']} steps)"
                for s in sweeps
            )
            if line != last:
                print(f"{time.strftime('%H:%M:%S')} {line}", flush=True)
                last = line
            if all(state in TERMINAL for s in sweeps for state, n in s["states"].items() if n):
                for s in sweeps:
                    for job in s["jobs"]:
                        if job["state"] != "succeeded":
                            print(f"job {job['id']} ({s['name']}): {job['state']}", flush=True)
                return
            time.sleep(self.poll_s)

    @contextmanager
    def trained(self, specs: list[RunSpec], report_only: bool) -> Iterator[RunBook]:
        """The book open, with every run of ``specs`` trained first (unless ``report_only``:
        tabulate what is stored), closed after the caller's tabulation; every result script's
        frame."""
        try:
            self.open(run_jobs=not report_only)
            if not report_only:
                self.run_all(specs)
            yield self
        finally:
            self.close()

    def run_all(self, specs: list[RunSpec]) -> None:
        """Submit what is missing and wait for every run; Ctrl-C/SIGTERM stop the wait (and the
        book's own server, whose trainers checkpoint)."""
        if self.proc is not None:
            print(
                f"dashboard: {self.url}  (runs train there as jobs; log {self.data_dir}/server.log)"
            )

        def stop(*_: Any) -> None:
            raise KeyboardInterrupt

        signal.signal(signal.SIGTERM, stop)
        self.submit(specs)
        try:
            self.wait(specs)
        except KeyboardInterrupt:
            print("stopped: the jobs resume when the script is started again", flush=True)
            raise SystemExit(130) from None


def add_book_options(ap: Any, *, data_dir: str, steps: int, seeds: int, eval_every: int) -> None:
    """The options every result script shares: the run budget, the seeds, the book's server."""
    ap.add_argument("--steps", type=int, default=steps)
    ap.add_argument("--seeds", type=int, default=seeds)
    ap.add_argument("--first-seed", type=int, default=0, help="seeds first … first+seeds−1")
    ap.add_argument("--parallel", type=int, default=2)
    ap.add_argument("--eval-every", type=int, default=eval_every)
    ap.add_argument("--data-dir", type=Path, default=Path(data_dir),
                    help="data dir of the server the script starts (its dashboard shows the runs)")  # fmt: skip
    ap.add_argument("--server", help="submit to this running anycost server instead")
    ap.add_argument("--report", action="store_true", help="only write the table from stored runs")


def check_book_options(a: Any) -> None:
    """One line on stderr and exit code 2 for a budget that cannot run."""
    if min(a.steps, a.seeds, a.parallel, a.eval_every) <= 0 or a.first_seed < 0:
        print("error: --steps, --seeds, --parallel, --eval-every must be > 0 and --first-seed "
              ">= 0", file=sys.stderr)  # fmt: skip
        sys.exit(2)


READING = "## Reading"


def write_markdown(path: Path, text: str) -> None:
    """Write a table's markdown, keeping the `## Reading` section a person wrote under the last
    one (what the numbers say against the paper): a re-run re-tabulates, it does not erase it."""
    kept = ""
    if path.is_file():
        old = path.read_text()
        if (at := old.find(f"\n{READING}\n")) >= 0:
            kept = old[at:]
    path.write_text(text.rstrip("\n") + "\n" + kept)
