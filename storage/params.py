"""Flattening a nested config into dotted parameter keys (`mpo.epsilon` = "0.1")."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from typing import Any


def flatten(config: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    for k, v in config.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and v:
            out.update(flatten(v, key + "."))
        else:
            out[key] = param_text(v)
    return out


def param_text(v: Any) -> str:
    """One canonical text per value, so `param.alpha=0.001` matches what a run logged."""
    if isinstance(v, str):
        return v
    if isinstance(v, bool) or v is None:
        return json.dumps(v)
    if isinstance(v, float) and v.is_integer():
        return repr(v)
    if isinstance(v, (int, float)):
        return repr(v)
    return json.dumps(v, sort_keys=True, default=str)


_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def param_number(text: str | None) -> float | None:
    """The number a param's text spells (`0.001`, `1e-3`, `32`), else None: what `params.lr < 0.01`
    compares. Booleans, `nan`, `inf` and text are not numbers here."""
    if text is None or not _NUMBER.fullmatch(text.strip()):
        return None
    v = float(text)
    return v if math.isfinite(v) else None
