"""Recording overhead: training throughput with ``record_rollouts`` on against off.

    uv run python bench/record.py [--task cartpole-swingup] [--steps 3000] [--eval-every 1000]

Trains the same config (task preset networks, full-length evaluation episodes, one per
protocol) twice into a tmp SQLite store, once without and once with recording, and reports:

    overhead_pct     time spent recording (rollout capture and writing, heatmaps, series,
                     artifacts) as a share of the rest of the recorded run: the cost of
                     recording itself, free of the run-to-run noise of a shared machine
    ab_overhead_pct  1 − (env steps/s with recording) / (env steps/s without), the end-to-end
                     difference (noisier: other processes share the cores)

The last line is JSON with both numbers and their inputs; the budget is 5 %.
"""

from __future__ import annotations

import argparse
import io
import json
import tempfile
import time
from pathlib import Path

from storage.tracker import Tracker
from trainer.config import TrainConfig
from trainer.loop import Trainer


def train(cfg: TrainConfig, data: Path) -> tuple[float, float, Trainer]:
    """(wall seconds, env steps per second, the trainer) of one run."""
    tracker = Tracker.from_uri(f"sqlite:///{data / 'anycost.db'}", data_dir=data)
    tracker.start_run(config=cfg.model_dump(mode="json"), task=cfg.task, method=cfg.method)
    trainer = Trainer(cfg, tracker, out=io.StringIO())
    t0 = time.perf_counter()
    trainer.run()
    wall = time.perf_counter() - t0
    tracker.close()
    return wall, trainer.env_steps / wall, trainer


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="cartpole-swingup")
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--eval-every", type=int, default=1000)
    args = p.parse_args()
    base = dict(
        task=args.task, steps=args.steps, eval_every=args.eval_every, eval_episodes=1,
        learning_starts=1000, checkpoint_every=10**9, log_every=1000, device="cpu",
    )  # fmt: skip
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for record in (False, True):
            data = Path(tmp) / ("on" if record else "off")
            data.mkdir()
            wall, sps, trainer = train(TrainConfig(**base, record_rollouts=record), data)
            rec = trainer.recorder
            results[record] = (wall, sps, rec.seconds if rec else 0.0)
            print(f"record_rollouts={record}: {wall:.1f} s, {sps:.1f} env steps/s"
                  + (f", recording {rec.seconds:.2f} s" if rec else ""), flush=True)  # fmt: skip
    wall_on, sps_on, rec_s = results[True]
    _, sps_off, _ = results[False]
    print(json.dumps({
        "task": args.task, "steps": args.steps, "eval_every": args.eval_every,
        "evaluations": args.steps // args.eval_every + 1,
        "record_seconds": round(rec_s, 3), "wall_seconds_on": round(wall_on, 2),
        "steps_per_s_off": round(sps_off, 1), "steps_per_s_on": round(sps_on, 1),
        "ab_overhead_pct": round(100 * (1 - sps_on / sps_off), 2),
        "overhead_pct": round(100 * rec_s / (wall_on - rec_s), 2),
    }))  # fmt: skip


if __name__ == "__main__":
    main()
