"""``python -m trainer.viewer`` / ``anycost view``: open a run in the viser viewer.

    anycost view --run 3 --mode live [--checkpoint PATH] [--port 8080]
    anycost view --run 3 --mode replay [--rollout ARTIFACT]

Starts a viser server on 127.0.0.1 and prints ``viewer: <url>`` and ``state: <url>`` (the
JSON debug endpoint, trainer/viewer/debug.py), then serves until Ctrl-C, SIGTERM, or
``--idle-timeout`` seconds without a connected browser. A bad run id, a missing checkpoint or
rollout prints one line on stderr and exits with code 2. Replay without a recorded rollout
records one episode from the checkpoint first (and says so).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from storage.cli import Parser, fail

FRAME_S = 1 / 60  # the serving loop's period; viser sends at most ~60 updates/s anyway


def build_parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="anycost view",
        description="Replay a rollout or run a policy live in viser.",
        named=False,
    )  # `error: …` lines, which the backend reads from a viewer's log
    p.add_argument("--run", type=int, required=True, help="run id")
    p.add_argument("--mode", choices=("replay", "live"), default="live")
    p.add_argument("--checkpoint", help="checkpoint file or artifact path (default: the latest)")
    p.add_argument("--rollout", help="rollout .npz: file, artifact path or id (default: latest)")
    p.add_argument("--port", type=int, default=8080, help="viser port (default 8080; 0: free)")
    p.add_argument("--state-port", type=int, default=0, help="debug JSON port (default: free)")
    p.add_argument("--tracking-uri", help="sqlite:///…, postgresql://… or http://host:port "
                   "(default: $ANYCOST_TRACKING_URI, else <data dir>/anycost.db)")  # fmt: skip
    p.add_argument("--data-dir", default="./data", help="data directory (default ./data)")
    p.add_argument("--idle-timeout", type=float, default=600.0,
                   help="stop after this many seconds without a browser (default 600)")  # fmt: skip
    p.add_argument("--record-steps", type=int, default=1000,
                   help="replay without a rollout: steps of the episode recorded (default 1000)")  # fmt: skip
    return p


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _open(args: argparse.Namespace):
    """(source, policy or None, rollout or None), or exit 2 with the reason.

    The run, checkpoint and rollout are looked up before torch is imported, so that a typo
    costs a second, not the several a torch import takes.
    """
    from storage.tracker import redact_uri, resolve_tracking_uri
    from trainer.scene.rollout import RolloutError, load_rollout
    from trainer.viewer.record import record_rollout
    from trainer.viewer.source import RunSource, SourceError

    data_dir = Path(args.data_dir)
    uri = resolve_tracking_uri(args.tracking_uri, data_dir)
    if uri.startswith("sqlite:///") and not Path(uri.removeprefix("sqlite:///")).is_file():
        fail(f"--tracking-uri: no database at {uri.removeprefix('sqlite:///')}")
    try:
        source = RunSource(uri, data_dir, args.run)
        rollout_path = source.rollout(args.rollout) if args.mode == "replay" else None
        needs_policy = args.mode == "live" or rollout_path is None or args.checkpoint
        ckpt = source.checkpoint(args.checkpoint) if needs_policy else None
        rollout = load_rollout(rollout_path) if rollout_path is not None else None
    except (SourceError, RolloutError) as e:
        fail(str(e))
    except Exception as e:  # a database that cannot be read: one line
        first = str(e).splitlines()[0] if str(e) else repr(e)
        fail(f"cannot read run {args.run} from {redact_uri(uri)}: {first}")
    if ckpt is None:
        return source, None, rollout

    import torch

    from trainer.viewer.policy import CheckpointError, ViewerPolicy

    torch.set_num_threads(1)
    try:
        policy = ViewerPolicy(ckpt)
    except CheckpointError as e:
        fail(str(e))
    if args.mode == "replay" and rollout is None:
        print(f"run {args.run} has no recorded rollout: recording one from {ckpt.name}", flush=True)
        rollout = record_rollout(policy, args.record_steps)
    return source, policy, rollout


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.port < 0 or args.port > 65535:
        fail("--port: must be in 0..65535")
    source, policy, rollout = _open(args)

    import viser

    from trainer.viewer.debug import serve_state
    from trainer.viewer.live import LiveViewer
    from trainer.viewer.replay import ReplayViewer

    port = args.port or _free_port()
    server = viser.ViserServer(host="127.0.0.1", port=port, label=f"anycost run {args.run}",
                               verbose=False)  # fmt: skip
    if args.mode == "live":
        keys = ("eval/sampled/penalty_full",
                "eval/sampled/overshoot" if policy.env.spec.velocity_task else "eval/reward")  # fmt: skip
        viewer = LiveViewer(server, policy, source.eval_points(keys))
    else:
        from trainer.task_specs import get_spec
        from trainer.tasks import make_env

        task = rollout.task or source.run.task
        env = policy.env if policy is not None else make_env(task)
        spec = get_spec(env.spec.name)
        units = {"reward": spec.reward_unit, "cost": "+".join(spec.cost_units)}
        viewer = ReplayViewer(server, env.physics.model.ptr, env.physics.data.ptr, rollout, units)

    state_server = serve_state(lambda: {**viewer.state(), "clients": len(server.get_clients())},
                               args.state_port)  # fmt: skip
    url = f"http://127.0.0.1:{server.get_port()}/"
    print(f"viewer: {url}", flush=True)
    print(f"state: http://127.0.0.1:{state_server.server_address[1]}/state", flush=True)

    stop = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.append(True))
    last = seen = time.monotonic()
    try:
        while not stop:
            now = time.monotonic()
            viewer.tick(now - last)
            last = now
            if server.get_clients():
                seen = now
            elif now - seen > args.idle_timeout:
                print(f"no browser for {args.idle_timeout:g} s: stopping", flush=True)
                break
            time.sleep(max(0.0, FRAME_S - (time.monotonic() - now)))
    finally:
        state_server.shutdown()
        server.stop()
        source.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
