"""One run as a directory of plain files, to commit, copy or import into any store.

    run.json       the run's fields (name, experiment, task, method, seed, config, tags, notes),
                   its start and end (seconds from its first point: `started_s`, `ended_s`),
                   its params, its events, and a manifest of the files below
    metrics.npz    every point of every series: ``keys`` (the key names), and per point
                   ``key_index``, ``steps``, ``values``, ``wall_times`` (seconds since the run's
                   first point), in key then step order
    files/…        the artifacts chosen at export (checkpoint, rollouts, heatmaps), by their path

Everything is read back without running code: JSON, and .npz arrays with ``allow_pickle=False``.
`results/demo_export.py` writes the demo run's bundle; `storage/importers/bundle.py` imports one.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from storage.store import Store
from storage.utc import as_utc

FORMAT = "anycost-run-bundle/1"
RUN_FIELDS = ("name", "experiment", "task", "method", "seed", "config", "tags", "notes")


class BundleError(ValueError):
    """A directory that is not a run bundle this code wrote (one line naming what is wrong)."""


@dataclass
class Bundle:
    run: dict[str, Any]
    params: dict[str, Any]
    events: list[dict[str, Any]]
    artifacts: list[dict[str, Any]]
    """{"path", "kind", "step", "metadata"}; the file is files/<path>"""
    series: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)
    """key → (steps, values, wall times relative to the run's first point)"""
    root: Path = Path(".")

    def file(self, path: str) -> Path:
        return self.root / "files" / path


def export_run(
    store: Store, run_id: int, dest: Path, keep: list[dict[str, Any]], **fields: Any
) -> Bundle:
    """Write run `run_id` of `store` to `dest` (replaced), with the artifacts in `keep` (rows of
    `store.list_artifacts`, as dicts) copied under files/; `fields` (name=…, notes=…) replace
    the run's own."""
    unknown = set(fields) - set(RUN_FIELDS)
    if unknown:
        raise ValueError(f"not run fields: {sorted(unknown)}")
    run = store.get_run(run_id)
    experiment = store.get_experiment(run.experiment_id).name
    full = store.read_full(run_id)
    t0 = min((float(s.wall_times[0]) for s in full.values() if len(s)), default=0.0)
    if dest.exists():
        shutil.rmtree(dest)
    (dest / "files").mkdir(parents=True)
    keys = sorted(full)
    index = np.concatenate([np.full(len(full[k]), i, np.int32) for i, k in enumerate(keys)] or
                           [np.zeros(0, np.int32)])  # fmt: skip
    cat = lambda attr, dtype: np.concatenate(  # noqa: E731
        [getattr(full[k], attr).astype(dtype) for k in keys] or [np.zeros(0, dtype)]
    )
    np.savez_compressed(
        dest / "metrics.npz", keys=np.array(keys, dtype=np.str_), key_index=index,
        steps=cat("steps", np.int64), values=cat("values", np.float64),
        wall_times=cat("wall_times", np.float64) - t0,
    )  # fmt: skip
    for art in keep:
        target = dest / "files" / art["path"]
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(store.artifact_file(run_id, art["path"]), target)
    fields = {"name": run.name, "experiment": experiment, "task": run.task,
              "method": run.method, "seed": run.seed, "config": run.config,
              "tags": run.tags, "notes": run.notes, **fields}  # fmt: skip
    events = [{"kind": e.kind, "step": e.step, "payload": e.payload}
              for e in store.list_events(run_id)]  # fmt: skip
    manifest = [{k: art[k] for k in ("path", "kind", "step", "metadata")} for art in keep]
    times = {k: _seconds(getattr(run, k), t0) for k in ("started_at", "ended_at")}
    fields["started_s"], fields["ended_s"] = times["started_at"], times["ended_at"]
    doc = {"format": FORMAT, "run": fields, "params": store.get_params(run_id),
           "events": events, "artifacts": manifest}  # fmt: skip
    (dest / "run.json").write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    return read_bundle(dest)


def read_bundle(root: Path) -> Bundle:
    """The bundle at `root`; BundleError when it is not one."""
    try:
        doc = json.loads((root / "run.json").read_text())
    except FileNotFoundError:
        raise BundleError(f"{root}: no run.json (not a run bundle)") from None
    except (OSError, ValueError) as e:
        raise BundleError(f"{root}/run.json: {e}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise BundleError(f"{root}/run.json: not a {FORMAT} file")
    try:
        with np.load(root / "metrics.npz", allow_pickle=False) as z:
            keys = [str(k) for k in z["keys"]]
            index, steps = z["key_index"], z["steps"]
            values, walls = z["values"], z["wall_times"]
    except (OSError, ValueError, KeyError) as e:
        raise BundleError(f"{root}/metrics.npz: {e}") from None
    series = {}
    for i, key in enumerate(keys):
        sel = index == i
        series[key] = (steps[sel], values[sel], walls[sel])
    fields = (*RUN_FIELDS, "started_s", "ended_s")
    bundle = Bundle({k: doc["run"].get(k) for k in fields}, doc.get("params") or {},
                    doc.get("events") or [], doc.get("artifacts") or [], series, root)  # fmt: skip
    for art in bundle.artifacts:
        path = bundle.file(art["path"])
        # a manifest path may not climb out of files/ (a bundle can come from anywhere)
        if not path.resolve().is_relative_to((root / "files").resolve()) or not path.is_file():
            raise BundleError(f"{root}: artifact {art['path']!r} is missing from files/")
    return bundle


def _seconds(t: datetime | None, t0: float) -> float | None:
    if t is None:
        return None
    return as_utc(t).timestamp() - t0
