"""Checkpoint files, and reading them back without running code from them.

A checkpoint file may have come from anywhere the store accepts files from, so it is opened with
``torch.load(weights_only=True)``: tensors, numbers, strings and plain lists/dicts only. A pickle
that asks for anything else (a ``__reduce__`` payload, a class, a function) is refused before it
is executed, and the caller gets one line naming the file. ``trainer/loop.py`` saves only such
plain data (network and optimiser state dicts, dual tensors, step counters, the config as JSON).

The replay goes beside it in a file of its own (``save_replay``): a zip of .npy arrays (numpy's
.npz layout), read back with ``allow_pickle=False``, so it too can hold nothing but numbers.
Level-1 deflate: the write happens while the trainer is stopping, inside the scheduler's grace
period, and float rows compress little more at higher levels.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch


class CheckpointError(ValueError):
    """A checkpoint file that is missing, unreadable or not one the trainer wrote."""


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """The checkpoint's state dict; CheckpointError (one line) for anything else."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        state = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as e:  # pickle refusals, truncated zips, bad magic: all "no"
        raise CheckpointError(f"checkpoint {path} refused: {_reason(e)}") from None
    if not isinstance(state, dict):
        raise CheckpointError(f"checkpoint {path} refused: not a trainer checkpoint (no dict)")
    return state


def _reason(e: Exception) -> str:
    # torch's weights_only message is a page of advice; one of its lines says what was refused
    # ("Trying to load unsupported GLOBAL posix.system whose module posix is blocked.").
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    refused = next((ln for ln in lines if "unsupported" in ln.lower()), None)
    if refused:
        return f"it holds more than tensors and plain data, not loaded ({refused[:200]})"
    return (lines[0] if lines else type(e).__name__)[:200]


def save_replay(path: str | Path, arrays: dict[str, np.ndarray]) -> None:
    """Write `arrays` (SequenceReplay.state_arrays) as a compressed .npz at `path`."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for name, arr in arrays.items():
            with zf.open(f"{name}.npy", "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asarray(arr), allow_pickle=False)


def load_replay(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a file `save_replay` wrote; CheckpointError (one line) for anything else."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            return {name: npz[name] for name in npz.files}
    except Exception as e:  # object arrays (pickles), truncated zips, not a zip: all "no"
        raise CheckpointError(f"replay {Path(path).name} refused: {_reason(e)}") from None
