"""Reading a checkpoint back without running code from it.

A checkpoint file may have come from anywhere the store accepts files from, so it is opened with
``torch.load(weights_only=True)``: tensors, numbers, strings and plain lists/dicts only. A pickle
that asks for anything else (a ``__reduce__`` payload, a class, a function) is refused before it
is executed, and the caller gets one line naming the file. ``trainer/loop.py`` saves only such
plain data (network and optimiser state dicts, dual tensors, step counters, the config as JSON).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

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
