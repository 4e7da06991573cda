"""Flattening a nested config into dotted parameter keys (`mpo.epsilon` = "0.1")."""

from __future__ import annotations

import json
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
