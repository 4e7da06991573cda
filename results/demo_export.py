"""Write the dashboard's demo run (results/demo/cheetah-conditional/) from a trained run.

    uv run python results/demo_export.py [--data-dir ~/.cache/anycost/table3] [--run-id N]

The demo is Table III's constrained column (results/table3_cheetah.py trains it with rollouts
recorded): a conditional constrained cheetah-velocity policy. By default the newest succeeded
constrained run of the `table3-cheetah` experiment in the book's store. The bundle
(storage/run_bundle.py) keeps every metric point, the events, the λ heatmaps, the last
evaluation's rollout and a checkpoint cut to what the viewer loads (policy and critic weights,
config, steps: no optimiser state, no target networks), so it is small enough to commit.
`anycost import-demo` imports it; `make run` does so into an empty store.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from backend.cli.demo import DEMO_BUNDLE  # noqa: E402
from storage.run_bundle import export_run  # noqa: E402
from storage.store import Store  # noqa: E402
from trainer.checkpoint import load_checkpoint  # noqa: E402

NAME = "demo: conditional constrained cheetah"
NOTES = ("The demo run (results/demo/README.md): Table III's constrained column, trained on "
         "targets z ~ U[0.5, 2] m/s for 100k steps. Open it live from this page (viser) and "
         "move the target slider: it follows z within 0.15 m/s over 1.0–1.5 m/s.")  # fmt: skip
VIEWER_KEYS = ("env_steps", "last_eval", "last_eval_step", "config")
KEEP_KINDS_ALL = ("lambda-heatmap",)  # every one: the run page steps through them
KEEP_KINDS_LAST = ("checkpoint", "rollout-states", "rerun-rollout")  # the last evaluation's


def viewer_checkpoint(src: Path, dest: Path) -> None:
    """`src` with only what trainer/viewer/policy.py reads."""
    state = load_checkpoint(src)
    learner = state["learner"]
    small = {k: state[k] for k in VIEWER_KEYS if k in state}
    small["learner"] = {"policy": learner["policy"], "critic": learner["critic"]}
    torch.save(small, dest)


def chosen(store: Store, run_id: int) -> list[dict]:
    arts = [a.to_dict() for a in store.list_artifacts(run_id)]
    keep = [a for a in arts if a["kind"] in KEEP_KINDS_ALL]
    for kind in KEEP_KINDS_LAST:
        of_kind = [a for a in arts if a["kind"] == kind]
        if of_kind:
            keep.append(max(of_kind, key=lambda a: a["step"] or 0))
    return keep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data-dir", type=Path, default=Path("~/.cache/anycost/table3"))
    ap.add_argument("--run-id", type=int)
    ap.add_argument("--out", type=Path, default=DEMO_BUNDLE)
    a = ap.parse_args()
    data_dir = a.data_dir.expanduser()
    db = data_dir / "anycost.db"
    if not db.is_file():
        print(f"error: {db}: no store there (--data-dir)", file=sys.stderr)
        sys.exit(2)
    store = Store(f"sqlite:///{db}", data_dir)
    try:
        run_id = a.run_id
        if run_id is None:
            runs, _ = store.list_runs(
                status="succeeded", method="constrained", filter="experiment = table3-cheetah"
            )
            if not runs:
                print("error: no succeeded constrained table3-cheetah run (--run-id)",
                      file=sys.stderr)  # fmt: skip
                sys.exit(2)
            run_id = runs[0].id
        keep = chosen(store, run_id)
        # the book's sweep:N tag names a sweep of a store the demo does not come with
        tags = [t for t in store.get_run(run_id).tags if not t.startswith("sweep:")]
        bundle = export_run(store, run_id, a.out, keep, name=NAME, notes=NOTES, tags=tags)
        for art in keep:
            if art["kind"] == "checkpoint":
                with tempfile.TemporaryDirectory() as tmp:
                    small = Path(tmp) / "checkpoint.pt"
                    viewer_checkpoint(bundle.file(art["path"]), small)
                    small.replace(bundle.file(art["path"]))
        size = sum(p.stat().st_size for p in a.out.rglob("*") if p.is_file())
        print(f"run {run_id} → {a.out} ({size / 1e3:.0f} kB, {len(keep)} files)")
    finally:
        store.close()


if __name__ == "__main__":
    main()
