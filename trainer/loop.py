"""The training loop: env steps, learner updates, evaluation, checkpoints, progress lines.

All metrics go through ``storage.tracker.Tracker`` at the env step they belong to. A checkpoint
(networks, optimisers, duals, step counters) is written every ``checkpoint_every`` steps, at the
end, and when SIGTERM/SIGINT arrives; ``resume=True`` loads the run's latest checkpoint so the
step count and the metric steps continue. The checkpoint written when the run stops (a signal
or the end) has the replay beside it (``checkpoint_replay``, a compressed .npz artifact of kind
"replay" at the same step), so a run resumed from it learns on at once from the data it had; the
periodic checkpoints have none (one replay per stop, not one per checkpoint: it dwarfs the
networks), so a resume from one of those, after a SIGKILL, refills ``learning_starts`` steps with
the restored policy first. Either way the actors start new episodes.
"""

from __future__ import annotations

import random
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import torch

from storage.system_metrics import ProcessUsage
from trainer.actor import ActingPolicy, Actor, ActorPool, build_env, build_policy
from trainer.checkpoint import CheckpointError, load_checkpoint, load_replay, save_replay
from trainer.config import TrainConfig
from trainer.diagnostics import DiagnosticsProbe
from trainer.evaluate import evaluate
from trainer.immediate_cost import immediate_cost_for
from trainer.learner import METRICS_EVERY, Learner, wants_compile
from trainer.methods import get_method
from trainer.recording import create_recorder
from trainer.replay import SequenceReplay, Transitions
from trainer.stopping import StopRequest


def resolve_device(name: str) -> torch.device:
    """auto → cuda when available, else cpu; cuda without a GPU is a ValueError."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("device: cuda requested but no CUDA device is available")
    return torch.device(name)


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


class _Mean:
    """Running means of metric dicts between two log points."""

    def __init__(self) -> None:
        self.sums: dict[str, float] = {}
        self.n = 0

    def add(self, m: dict[str, float]) -> None:
        for k, v in m.items():
            self.sums[k] = self.sums.get(k, 0.0) + v
        self.n += 1

    def pop(self) -> dict[str, float]:
        out = {k: v / self.n for k, v in self.sums.items()} if self.n else {}
        self.sums, self.n = {}, 0
        return out


class Trainer:
    """Owns the actor(s), the replay and the learner for one run, logging to ``tracker``."""

    def __init__(self, cfg: TrainConfig, tracker: Any, out: TextIO = sys.stdout) -> None:
        torch.set_num_threads(1)
        seed_everything(cfg.seed)
        self.cfg, self.tracker, self.out = cfg, tracker, out
        self.device = resolve_device(cfg.device)
        self.method = get_method(cfg)
        self.actor = Actor(cfg, seed=cfg.seed) if cfg.actors == 1 else None
        env = self.actor.env if self.actor else build_env(cfg, cfg.seed)
        self.eval_env = build_env(cfg, cfg.seed + 10_000, reward_mode="task")
        self.eval_policy = ActingPolicy(build_policy(cfg, env), env, cfg.seed + 20_000)
        self.replay = SequenceReplay(
            cfg.replay_size, env.obs_size, env.goal_size, env.action_size, env.n_costs,
            streams=cfg.actors, seed=cfg.seed,
        )  # fmt: skip
        compile_update = wants_compile(cfg)
        self.learner = Learner(
            cfg, self.method, env.obs_size, env.goal_size, env.action_size, env.n_costs,
            self.replay, self.device, compile_update, self._compile_failed,
            immediate_cost=immediate_cost_for(cfg, env),
        )  # fmt: skip
        if compile_update:
            self._print("learner: torch.compile on (the first update compiles it, 10-40 s once)")
        self.env_steps = 0
        self.learn_from = cfg.learning_starts  # env step at which updates start (or restart)
        self.update_base = 0  # learner updates done before learn_from
        self.last_eval: dict[str, float] = {}
        self.last_eval_step: int | None = None  # env step of the last evaluation
        self._means = _Mean()
        self._episodes: list[dict[str, float]] = []
        # Where the wall time goes (seconds in this process, logged as time/<part>_s): acting in
        # the env, learner updates, evaluations, checkpoints, logging.
        self.clock = dict.fromkeys(("act", "learn", "eval", "checkpoint", "log"), 0.0)
        self._usage = ProcessUsage() if cfg.system_metrics else None  # sys/ metrics
        self.recorder = create_recorder(cfg, tracker, self.learner)  # None: record_rollouts off
        self.probe = DiagnosticsProbe(
            self.learner, self.method, cfg
        )  # diag/ metrics per evaluation

    # --- public -------------------------------------------------------------------------------
    def resume(self) -> bool:
        """Load the run's latest checkpoint; False when it has none."""
        arts = self.tracker.list_artifacts(kind="checkpoint")
        if not arts:
            return False
        with tempfile.TemporaryDirectory() as tmp:
            path = self.tracker.download_artifact(arts[-1]["path"], tmp)
            try:
                state = load_checkpoint(path, map_location=self.device)
            except CheckpointError as e:
                raise CheckpointError(f"cannot resume from {arts[-1]['path']}: {e}") from None
        self.learner.load_state_dict(state["learner"])
        self.env_steps = int(state["env_steps"])
        self.last_eval = state.get("last_eval", {})
        self.last_eval_step = state.get("last_eval_step")
        restored = self._resume_replay()
        # with the replay back, updates go on from the next env step; without it, they wait for
        # learning_starts fresh steps (a replay of a few transitions would be overfitted)
        self.learn_from = self.env_steps + (1 if restored else self.cfg.learning_starts)
        self.update_base = self.learner.updates
        if self.actor:
            self.actor.policy.load(self.learner.policy_weights())
        # What an earlier attempt logged after its checkpoint (it was killed before the next one)
        # is logged again from here on: drop it, so that no step is stored twice.
        dropped = self.tracker.rewind(self.env_steps)
        note = f"; discarded {dropped} points logged after it" if dropped else ""
        note += f"; replay of {restored} transitions restored" if restored else ""
        self._print(f"resumed from {arts[-1]['path']} at step {self.env_steps}{note}")
        return True

    def _resume_replay(self) -> int:
        """Refill the replay from the "replay" artifact saved at the checkpoint's step, if any;
        the number of transitions restored (0: none saved, or one that does not fit this run,
        said in a line)."""
        saved = [a for a in self.tracker.list_artifacts(kind="replay") if a["step"] == self.env_steps]  # fmt: skip
        if not saved:
            return 0
        with tempfile.TemporaryDirectory() as tmp:
            path = self.tracker.download_artifact(saved[-1]["path"], tmp)
            try:
                return self.replay.load_state_arrays(load_replay(path))
            except (CheckpointError, ValueError) as e:
                self._print(
                    f"replay not restored ({e}): refilling {self.cfg.learning_starts} steps"
                )
                return 0

    def run(self) -> str:
        """Train to ``cfg.steps`` env steps; returns the final status ("succeeded"/"cancelled").

        SIGTERM/SIGINT stop the loop; their handler (trainer/stopping.py) stays installed until
        the checkpoint and the final status are stored, so a second signal cannot cut them short.
        """
        with StopRequest() as stop:
            self.tracker.set_status("running")
            self._t0, self._steps0, self._updates0 = (
                time.time(),
                self.env_steps,
                self.learner.updates,
            )
            self._next = {
                "log": self._after(self.cfg.log_every),
                "eval": self._after(self.cfg.eval_every),
                "ckpt": self._after(self.cfg.checkpoint_every),
            }
            pool = None
            try:
                if self.actor is None:
                    pool = ActorPool(self.cfg, self.learner.policy_weights())
                while self.env_steps < self.cfg.steps and not stop:
                    if pool is None:
                        self._collect_inprocess()
                    else:
                        self._collect_pool(pool)
                    self._periodic()
            finally:
                if pool is not None:
                    pool.close()
            if stop:
                self._print(f"{stop.describe()} at step {self.env_steps}")
            elif self.last_eval_step != self.env_steps:  # the periodic one may have just run
                self._evaluate()
            if self._means.n or self._episodes:  # what the last interval left unlogged
                self._log_interval()
            if self.recorder:
                self.recorder.close()
            self.checkpoint()
            status = "cancelled" if stop else "succeeded"
            self.tracker.set_status(status)
            if self.cfg.checkpoint_replay:  # after the status: the larger write comes last
                try:
                    self.save_replay()
                except Exception as e:  # the run is done either way: a resume refills instead
                    self._print(f"replay not saved ({type(e).__name__}: {e}); a resume refills it")
            ignored = f" (ignored {stop.repeats} more {stop.requested})" if stop.repeats else ""
        self._print(f"{status} at step {self.env_steps}{ignored}")
        return status

    def checkpoint(self) -> str:
        state = {
            "learner": self.learner.state_dict(),
            "env_steps": self.env_steps,
            "last_eval": self.last_eval,
            "last_eval_step": self.last_eval_step,
            "config": self.cfg.model_dump(mode="json"),
        }
        name = f"checkpoints/step_{self.env_steps}.pt"
        # Every point logged up to this step is stored before the checkpoint that covers it is
        # registered: a resume from it (which discards the points after it) then loses none.
        self.tracker.flush(timeout_s=self.tracker.call_timeout_s)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "checkpoint.pt"
            torch.save(state, path)
            meta = {"updates": self.learner.updates}
            return self.tracker.log_artifact(
                str(path), kind="checkpoint", step=self.env_steps, metadata=meta, name=name
            )

    def save_replay(self) -> str:
        """The replay as a "replay" artifact at the current env step (beside its checkpoint)."""
        with self._timed("checkpoint"), tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "replay.npz"
            save_replay(path, self.replay.state_arrays())
            return self.tracker.log_artifact(
                str(path), kind="replay", step=self.env_steps,
                metadata={"transitions": len(self.replay)},
                name=f"checkpoints/replay_step_{self.env_steps}.npz",
            )  # fmt: skip

    # --- acting and learning ------------------------------------------------------------------
    def _collect_inprocess(self) -> None:
        assert self.actor is not None
        with self._timed("act"):
            tr, finished = self.actor.collect(1)
        self._add(0, tr, finished)
        if self._update() and self.learner.updates % self.cfg.weight_sync_every == 0:
            self.actor.policy.load(self.learner.policy_weights())

    def _collect_pool(self, pool: ActorPool) -> None:
        behind = self._owed_updates() > 0
        pool.drain(self._add, timeout=0.0 if behind else 0.5)
        synced = self.learner.updates // self.cfg.weight_sync_every
        for _ in range(50):  # bounded, so the queue keeps draining
            if not self._update():
                break
        if self.learner.updates // self.cfg.weight_sync_every != synced:
            pool.publish(self.learner.policy_weights())

    def _add(self, stream: int, tr: Transitions, finished: list[dict[str, float]]) -> None:
        self.replay.add(tr, stream)
        self.env_steps += len(tr)
        self._episodes += finished

    def _owed_updates(self) -> int:
        if self.env_steps < self.learn_from or not self.replay.can_sample(self.cfg.seq_len):
            return 0
        due = self.update_base + int(
            (self.env_steps - self.learn_from + 1) * self.cfg.updates_per_step
        )
        return due - self.learner.updates

    def _update(self) -> bool:
        """Do the updates owed so far (updates_per_step per env step); True if any ran.

        Learner metrics cost dozens of small tensor ops and host reads per update, so they are
        computed on every METRICS_EVERY-th update (and on the first of each log interval): the
        logged value is their mean over the interval, estimated from a sample of its updates.
        """
        owed = self._owed_updates()
        # read from the env step each time, so a resumed run takes up the bound where it was
        self.learner.duals.epsilon_cov = self.cfg.epsilon_cov_at(self.env_steps)
        self.learner.set_policy_lr(self.cfg.policy_lr_at(self.env_steps, self.learner.std_seen))
        self.learner.bound_slack = self.cfg.bound_slack_at(self.env_steps)
        with self._timed("learn"):
            for _ in range(owed):
                want = self._means.n == 0 or (self.learner.updates + 1) % METRICS_EVERY == 0
                metrics = self.learner.step(with_metrics=want)
                if want:
                    self._means.add(metrics)
        return owed > 0

    @contextmanager
    def _timed(self, part: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.clock[part] += time.perf_counter() - start

    # --- logging, evaluation, checkpoints -----------------------------------------------------
    def _after(self, every: int) -> int:
        return (self.env_steps // every + 1) * every

    def _periodic(self) -> None:
        for key, every, action in (
            ("log", self.cfg.log_every, self._log_interval),
            ("eval", self.cfg.eval_every, self._evaluate),
            ("ckpt", self.cfg.checkpoint_every, self.checkpoint),
        ):
            if self.env_steps >= self._next[key]:
                with self._timed({"ckpt": "checkpoint"}.get(key, key)):
                    action()
                self._next[key] = self._after(every)

    def _log_interval(self) -> None:
        dt = max(time.time() - self._t0, 1e-9)
        sps = (self.env_steps - self._steps0) / dt
        ups = (self.learner.updates - self._updates0) / dt
        metrics = self._means.pop()
        metrics.update({"env/steps_per_s": sps, "learner/updates_per_s": ups})
        metrics["env/replay_size"] = float(len(self.replay))
        metrics.update({f"time/{part}_s": seconds for part, seconds in self.clock.items()})
        if self._usage is not None:
            metrics.update(self._usage.sample())
        if self._episodes:
            for k in self._episodes[0]:
                metrics[k] = float(np.mean([e[k] for e in self._episodes]))
            metrics["env/episodes"] = float(len(self._episodes))
            self._episodes = []
        self.tracker.log_metrics(metrics, step=self.env_steps)
        if self.recorder:
            self.recorder.log_metrics(metrics, self.env_steps, self.learner.updates)
        left = self.cfg.steps - self.env_steps
        eta = _fmt_time(left / sps) if sps > 0 else "?"
        ev = (
            f"eval reward {self.last_eval['eval/reward']:.3f} penalty "
            f"{self.last_eval['eval/penalty']:.3f}"
            if self.last_eval
            else "eval -"
        )
        pct = 100.0 * self.env_steps / self.cfg.steps
        self._print(
            f"step {self.env_steps}/{self.cfg.steps} ({pct:.0f}%) | {sps:.0f} steps/s | "
            f"{ups:.0f} updates/s | {ev} | ETA {eta}"
        )

    def _evaluate(self) -> None:
        self.eval_policy.load(self.learner.policy_weights())
        observer = self.recorder.observer() if self.recorder else None
        metrics = evaluate(self.eval_env, self.eval_policy, self.cfg, observer, self.probe)
        self.last_eval, self.last_eval_step = metrics, self.env_steps
        self.tracker.log_metrics(metrics, step=self.env_steps)
        if self.recorder:
            self.recorder.after_evaluation(self.env_steps, self.learner.updates)
            self.recorder.log_metrics(metrics, self.env_steps, self.learner.updates)
        self.tracker.log_event("eval", metrics, step=self.env_steps)

    def _compile_failed(self, reason: str) -> None:
        """The learner fell back to eager mode: say so in the run's events, not only stderr."""
        if self.tracker is not None:
            self.tracker.log_event("warning", {"message": f"torch.compile failed: {reason}"})

    def _print(self, line: str) -> None:
        print(line, file=self.out, flush=True)


def _fmt_time(seconds: float) -> str:
    s = int(seconds)
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"
